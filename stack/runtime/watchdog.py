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
  interval: a 20 Hz perception fed 10 Hz scans is not slow at 60 ms a step.
- **stalled**: one step has not returned for ``max(safety.stall_min_s, safety.stall_factor x period)``.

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


def stall_after_s(period_s: float, safety: Any) -> float:
    """Seconds one step may run before its stage is stalled: ``max(stall_min_s, stall_factor * period)``."""
    return max(float(safety.stall_min_s), float(safety.stall_factor) * period_s)


def classify(
    *,
    busy_s: float | None,
    recent_step_s: list[float],
    period_s: float,
    expected_period_s: float,
    safety: Any,
) -> StageTiming:
    """The timing of one stage.

    ``busy_s``: seconds the step in progress has run (None when the stage is between steps);
    ``recent_step_s``: wall seconds of its recent completed steps; ``period_s``: its tick period;
    ``expected_period_s``: the interval it must keep (``period_s``, or its trigger's publish interval when
    that is longer); ``safety``: a ``SafetyConfig``.
    """
    if busy_s is not None and busy_s > stall_after_s(period_s, safety):
        return "stalled"
    if recent_step_s and statistics.median(recent_step_s) > safety.slow_factor * expected_period_s:
        return "slow"
    return "ok"


@dataclass
class _Track:
    busy_since: float | None = None
    steps: deque[tuple[float, float]] = field(default_factory=lambda: deque(maxlen=RECENT_STEPS))
    trigger: deque[tuple[float, int]] = field(default_factory=deque)
    timing: StageTiming = "ok"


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

    def check(
        self,
        name: str,
        now: float,
        *,
        period_s: float,
        trigger_version: int | None,
        safety: Any,
        active: bool = True,
    ) -> StageTiming:
        """Classify stage ``name`` at ``now`` (``trigger_version``: its single trigger mailbox's version, or
        None; ``active``: False for a stage that is failed or stopped, which is always ``ok`` here)."""
        with self._lock:
            track = self._tracks[name]
            expected = period_s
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
            timing: StageTiming = "ok"
            if active:
                timing = classify(
                    busy_s=busy,
                    recent_step_s=recent,
                    period_s=period_s,
                    expected_period_s=expected,
                    safety=safety,
                )
            track.timing = timing
            return timing

    def timing(self, name: str) -> StageTiming:
        """The stage's timing at the last check."""
        with self._lock:
            return self._tracks[name].timing

    def summary(self, name: str, now: float) -> dict[str, Any]:
        """``timing`` and ``busy_s`` (seconds in the current step, None between steps) for ``/status``."""
        with self._lock:
            track = self._tracks[name]
            busy = None if track.busy_since is None else round(now - track.busy_since, 3)
            return {"timing": track.timing, "busy_s": busy}
