"""Stage watchdog of the threaded runner: which stages are slow and which are stalled.

A Python thread cannot be killed, so a stage whose step never returns is detected from outside it: the
runner marks a stage busy while its thread is inside a step or a restart (:meth:`Watchdog.begin` /
:meth:`Watchdog.end`), and the runner's watchdog thread classifies every stage ``safety.watchdog_hz`` times
a second with :func:`classify`. The timing enters the stage's health (``StageHealth.timing``), so the
command gate, ``/status`` and the console see it; the thresholds are the stop timing table in
``docs/ARCHITECTURE.md`` ("Stopping").

- **slow**: the median wall time of the stage's recent steps exceeds ``safety.slow_factor`` x its expected
  period. A triggered stage (perception on scans, mapping on clouds) can only step as often as its trigger
  is published, so its expected period is the longer of its own period and its trigger's measured publish
  interval: a 20 Hz perception fed 10 Hz scans is not slow at 60 ms a step. It is never shorter than the
  stage's ``Stage.work_period_s`` (the global planner ticks at 10 Hz, but its A* is due at the replan rate).
- **stalled**: one step has not returned for ``max(safety.stall_min_s, safety.stall_factor x period)``, or,
  for a stage whose recent steps were long (a loaded machine), for ``safety.stall_factor`` x its longest
  step of the last :data:`STALL_HISTORY_S` s, at most ``safety.stall_max_s``: a step that takes as long
  as its predecessors under CPU pressure is late, not hung, and a hang is still caught.
- **behind**: the stage completes fewer steps per second than ``1 / safety.slow_factor`` of its expected
  rate (its own rate, or its trigger's publish rate when lower): which stage cannot keep its rate, shown
  in ``/status`` beside the achieved and expected rates; it does not change the speed by itself.

The stepped runner has no watchdog: its stage latencies are simulated, its wall-clock step times say
nothing about the robot, and its episodes stay bit for bit those of a run without one.
"""

from __future__ import annotations

import statistics
import threading
from collections import deque
from dataclasses import dataclass, field
from typing import Any

from stack.runtime.stats import StageTiming

#: Recent steps considered for "slow" (the median of at most this many, completed within the window).
RECENT_STEPS = 5
#: Seconds of trigger-mailbox history used to measure a trigger's publish interval.
TRIGGER_WINDOW_S = 2.0
#: Seconds of completed steps whose longest raises the stall time of a stage under CPU pressure.
STALL_HISTORY_S = 10.0
#: Seconds over which a stage's achieved step rate is measured.
RATE_WINDOW_S = 3.0
#: Steps kept per stage for the stall history and the achieved rate.
HISTORY_STEPS = 512
#: The stall history's longest step and the achieved rate are recomputed at most this often (s): the
#: watchdog runs at 50 Hz beside the stages and must stay cheap on a loaded machine.
HISTORY_EVERY_S = 0.25


def stall_after_s(period_s: float, safety: Any, longest_recent_s: float = 0.0) -> float:
    """Seconds one step may run before its stage is stalled: ``max(stall_min_s, stall_factor * period)``,
    raised to ``stall_factor * longest_recent_s`` (the longest recent completed step) up to
    ``stall_max_s``."""
    factor = float(safety.stall_factor)
    adaptive = min(float(safety.stall_max_s), factor * longest_recent_s)
    return max(float(safety.stall_min_s), factor * period_s, adaptive)


def achieved_rate_hz(step_ends: list[float], now: float, window_s: float = RATE_WINDOW_S) -> float:
    """Steps per second from the completion times ``step_ends`` (ascending, runner s) of the last
    ``window_s``: ``n / window`` once the stage has run that long, else over the span it has run."""
    ts = [t for t in step_ends if t >= now - window_s]
    if not ts:
        return 0.0
    if step_ends[0] < now - window_s:  # the history spans the whole window
        return len(ts) / window_s
    span = now - ts[0]
    return (len(ts) - 1) / span if len(ts) >= 2 and span > 0 else 0.0


def classify(
    *,
    busy_s: float | None,
    recent_step_s: list[float],
    period_s: float,
    expected_period_s: float,
    safety: Any,
    longest_recent_s: float = 0.0,
) -> StageTiming:
    """The timing of one stage.

    ``busy_s``: seconds the step in progress has run (None when the stage is between steps);
    ``recent_step_s``: wall seconds of its recent completed steps; ``period_s``: its tick period;
    ``expected_period_s``: the interval it must keep (``period_s``, or its trigger's publish interval when
    that is longer); ``safety``: a ``SafetyConfig``; ``longest_recent_s``: its longest completed step of
    the last :data:`STALL_HISTORY_S` s (raises the stall time, see :func:`stall_after_s`).
    """
    if busy_s is not None and busy_s > stall_after_s(period_s, safety, longest_recent_s):
        return "stalled"
    if recent_step_s and statistics.median(recent_step_s) > safety.slow_factor * expected_period_s:
        return "slow"
    return "ok"


@dataclass
class _Track:
    busy_since: float | None = None
    steps: deque[tuple[float, float]] = field(default_factory=lambda: deque(maxlen=RECENT_STEPS))
    trigger: deque[tuple[float, int]] = field(default_factory=deque)
    history: deque[tuple[float, float]] = field(default_factory=lambda: deque(maxlen=HISTORY_STEPS))
    timing: StageTiming = "ok"
    achieved_hz: float | None = None
    expected_hz: float | None = None
    behind: bool = False
    longest_s: float = 0.0
    history_t: float = -float("inf")


class Watchdog:
    """Busy marks and step times of each stage (written by stage threads), timings (by the checker)."""

    def __init__(self, names: list[str]):
        self._lock = threading.Lock()
        self._tracks = {n: _Track() for n in names}

    def begin(self, name: str, t: float) -> None:
        """The stage's thread enters a step or a restart at runner time ``t``."""
        with self._lock:
            self._tracks[name].busy_since = t

    def end(self, name: str, t: float, step_s: float | None) -> None:
        """The stage's thread left it at ``t``; ``step_s``: wall seconds of a step that ran (None for a
        skipped tick, a restart or a step that raised)."""
        with self._lock:
            track = self._tracks[name]
            track.busy_since = None
            if step_s is not None:
                track.steps.append((t, step_s))
                track.history.append((t, step_s))

    def check(
        self,
        name: str,
        now: float,
        *,
        period_s: float,
        trigger_version: int | None,
        safety: Any,
        active: bool = True,
        work_period_s: float | None = None,
    ) -> StageTiming:
        """Classify stage ``name`` at ``now`` (``trigger_version``: its single trigger mailbox's version, or
        None; ``active``: False for a stage that is failed or stopped, which is always ``ok`` here;
        ``work_period_s``: ``Stage.work_period_s``, the period "slow" is judged against when longer than
        ``period_s``)."""
        with self._lock:
            track = self._tracks[name]
            expected = period_s
            slow_period = max(period_s, work_period_s or 0.0)
            if trigger_version is not None:
                marks = track.trigger
                marks.append((now, trigger_version))
                while marks and marks[0][0] < now - TRIGGER_WINDOW_S:
                    marks.popleft()
                (t0, v0), (t1, v1) = marks[0], marks[-1]
                if v1 > v0 and t1 - t0 > 0.25 * TRIGGER_WINDOW_S:
                    expected = max(period_s, (t1 - t0) / (v1 - v0))
            window = max(TRIGGER_WINDOW_S, RECENT_STEPS * expected)
            recent = [s for t, s in track.steps if t >= now - window]
            busy = None if track.busy_since is None else now - track.busy_since
            if now - track.history_t >= HISTORY_EVERY_S or now < track.history_t:
                track.history_t = now
                since = now - STALL_HISTORY_S
                track.longest_s = max((s for t, s in track.history if t >= since), default=0.0)
                self._judge_rate(track, now, expected, safety, active)
            timing: StageTiming = "ok"
            if active:
                timing = classify(
                    busy_s=busy,
                    recent_step_s=recent,
                    period_s=period_s,
                    expected_period_s=max(expected, slow_period),
                    safety=safety,
                    longest_recent_s=track.longest_s,
                )
            track.timing = timing
            return timing

    @staticmethod
    def _judge_rate(track: _Track, now: float, expected_period_s: float, safety: Any, active: bool) -> None:
        """The achieved step rate against the expected one (``behind``); unknown for an inactive stage or
        one that has not yet run a whole rate window."""
        ends = [t for t, _ in track.history]
        if not active or not ends or now - ends[0] < RATE_WINDOW_S:
            track.achieved_hz = track.expected_hz = None
            track.behind = False
            return
        track.achieved_hz = achieved_rate_hz(ends, now)
        track.expected_hz = 1.0 / expected_period_s
        track.behind = track.achieved_hz * safety.slow_factor < track.expected_hz

    def timing(self, name: str) -> StageTiming:
        """The stage's timing at the last check."""
        with self._lock:
            return self._tracks[name].timing

    def summary(self, name: str, now: float) -> dict[str, Any]:
        """``timing``, ``busy_s`` (seconds in the current step, None between steps), ``achieved_hz`` (steps
        per second, outputs or not), ``expected_hz`` and ``behind`` (as of the last check) for ``/status``."""
        with self._lock:
            track = self._tracks[name]
            busy = None if track.busy_since is None else round(now - track.busy_since, 3)
            achieved, expected = track.achieved_hz, track.expected_hz
            return {
                "timing": track.timing,
                "busy_s": busy,
                "achieved_hz": None if achieved is None else round(achieved, 2),
                "expected_hz": None if expected is None else round(expected, 2),
                "behind": track.behind,
            }
