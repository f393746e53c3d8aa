"""Discrete-event runner in simulated time: deterministic for a seed, independent of the machine's speed.

Each stage ticks at its configured rate; what a step produces becomes visible to the other stages
``stage.latency_s()`` later (the compute time measured on the robot), so a slow machine only makes the run
take longer in wall time, never changes its outcome.

Example (the benchmark's closed loop)::

    from stack.config import load_preset
    from stack.runtime import SteppedRunner, build_stages, SetGoal

    config = load_preset("sim-tuned", world="easy")
    stages = build_stages(config, world="easy", seed=3)
    runner = SteppedRunner(stages, config)
    runner.submit("mission", SetGoal("g1", 10.0, 0.0))
    result = runner.run_until(lambda r: r.goal_state() in ("succeeded", "aborted"), t_max=120.0)
    result.reason, result.t_end, result.trajectory[-1], result.goal.state
"""

from __future__ import annotations

import heapq
import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from stack.config import StackConfig
from stack.runtime.commands import RunnerCommands
from stack.runtime.mailbox import Bus
from stack.runtime.observer import Observable
from stack.runtime.slot import StageSlot
from stack.runtime.stage import Stage
from stack.runtime.stats import HealthSnapshot, StageHealth, wall

log = logging.getLogger(__name__)

_PUBLISH, _TICK = 0, 1  # at equal times, outputs land before ticks read them


@dataclass
class RunResult:
    """What one :meth:`SteppedRunner.run_until` call did.

    ``trajectory``: (N, 5) float rows (t, x, y, yaw, v) of the robot state sampled every ``record_dt`` (the
    source's ``truth_state`` when one is published, else ``state``);
    ``errors``: (t, stage, message) of every stage failure; ``stages``: per-stage measurements (simulated
    time); ``goal``: the last goal status (None without a mission stage).
    """

    reason: str
    t_end: float
    wall_s: float
    trajectory: np.ndarray
    stages: dict[str, dict[str, Any]]
    errors: list[tuple[float, str, str]] = field(default_factory=list)
    goal: Any = None
    collision: Any = None


class SteppedRunner(RunnerCommands, Observable):
    """Schedules ``stages`` in simulated time (see module docstring); ``add_observer`` sees each step and
    publication (:mod:`stack.runtime.observer`)."""

    def __init__(
        self,
        stages: Sequence[Stage],
        config: StackConfig | None = None,
        *,
        bus: Bus | None = None,
        record_dt: float = 0.1,
        raise_errors: bool = False,
    ):
        self.config = config or StackConfig()
        self.bus = bus or Bus()
        self.slots = [StageSlot(s, i) for i, s in enumerate(stages)]
        self.t = 0.0
        self.record_dt = record_dt
        self.raise_errors = raise_errors
        self._queue: list[tuple[float, int, int, int, Any]] = []
        self._seq = 0
        self._started = False
        self._traj: list[tuple[float, float, float, float, float]] = []
        self._next_record = 0.0
        self._errors: list[tuple[float, str, str]] = []
        self._has_truth = False  # a source publishes truth_state: the trajectory records it, not state

    # -- public API -------------------------------------------------------------------------------
    def goal_state(self) -> str | None:
        """State of the current goal (``active``, ``succeeded``...) or None."""
        goal = self.bus.latest("goal")
        return None if goal is None else goal.state

    def run_until(
        self, predicate: Callable[[SteppedRunner], bool] | None = None, t_max: float = 60.0
    ) -> RunResult:
        """Advance simulated time until ``predicate(self)`` holds (checked after every tick) or ``t_max``
        (absolute simulated seconds). Can be called again to continue the same run."""
        w0 = wall()
        self._start()
        start_errors = len(self._errors)
        reason = "t_max"
        while self._queue and self._queue[0][0] <= t_max + 1e-12:
            t, kind, _, _, payload = heapq.heappop(self._queue)
            self.t = t
            if kind == _PUBLISH:
                name, value, stamp = payload
                self.bus[name].put(value, stamp)
                self._notify_publish(name, value, t)
                continue
            self._tick(payload)
            if predicate is not None and predicate(self):
                reason = "predicate"
                break
        if reason == "t_max":
            self.t = max(self.t, t_max)
        goal = self.bus.latest("goal")
        return RunResult(
            reason=reason,
            t_end=self.t,
            wall_s=wall() - w0,
            trajectory=self.trajectory(),
            stages=self.stats(),
            errors=self._errors[start_errors:],
            goal=goal,
            collision=self.bus.latest("collision"),
        )

    def run_for(self, duration: float, predicate: Callable[[SteppedRunner], bool] | None = None) -> RunResult:
        """:meth:`run_until` ``self.t + duration``."""
        return self.run_until(predicate, self.t + duration)

    def trajectory(self) -> np.ndarray:
        """(N, 5) rows (t, x, y, yaw, v) of the robot state every ``record_dt`` since the run began (all
        :meth:`run_until` calls together)."""
        return np.asarray(self._traj, dtype=float).reshape(-1, 5)

    def stats(self) -> dict[str, dict[str, Any]]:
        """Per-stage measurements in simulated time (``hz``, ``steps``, ``state``...)."""
        return {s.name: s.summary(self.t) for s in self.slots}

    # -- internals --------------------------------------------------------------------------------
    def _push(self, t: float, kind: int, order: int, payload: Any) -> None:
        self._seq += 1
        heapq.heappush(self._queue, (t, kind, order, self._seq, payload))

    def _start(self) -> None:
        if self._started:
            return
        self._started = True
        for s in self.slots:
            s.stage.setup()
            self._push(self.t, _TICK, s.index, s)
        self._publish_health()

    def _publish_health(self) -> None:
        self.bus["health"].put(HealthSnapshot(self.t, {s.name: s.health for s in self.slots}), self.t)

    def _tick(self, slot: StageSlot) -> None:
        t = self.t
        period = 1.0 / max(slot.stage.rate_hz(), 1e-6)
        if slot.health.state == "failed":
            try:
                slot.restart()
                slot.health = StageHealth(
                    "starting", slot.health.errors, slot.health.last_error, slot.health.last_error_t
                )
            except Exception as exc:  # noqa: BLE001 - a stage that cannot restart stays failed
                slot.fail(t, exc)
                self._push(t + self.config.runner.restart_backoff_s, _TICK, slot.index, slot)
                return
            self._publish_health()
        was_running = slot.health.state == "running"
        try:
            out, _ = slot.execute(self.bus, t)
        except Exception as exc:  # noqa: BLE001 - failures are reported and the stage restarted
            if self.raise_errors:
                raise
            slot.fail(t, exc)
            slot.tick_period = None  # the grid restarts after the backoff
            self._errors.append((t, slot.name, slot.health.last_error))
            self._publish_health()
            self._push(t + max(self.config.runner.restart_backoff_s, period), _TICK, slot.index, slot)
            return
        if not was_running and slot.health.state == "running":
            self._publish_health()
        if out is not None:
            self._notify_step(slot.name, t, out, slot.last_cpu_s)
        if out:
            delay = slot.stage.latency_s()
            for name, value in out.items():
                if delay <= 0.0:
                    self.bus[name].put(value, t)
                    self._notify_publish(name, value, t)
                else:
                    self._push(t + delay, _PUBLISH, slot.index, (name, value, t))
            state = out.get("truth_state")
            if state is None and not self._has_truth:
                state = out.get("state")
            self._has_truth = self._has_truth or "truth_state" in out
            if state is not None and t >= self._next_record - 1e-9:
                p = state.pose
                self._traj.append((t, p.x, p.y, p.yaw, state.v))
                self._next_record = t + self.record_dt
        nxt = slot.next_tick(t, period)
        if math.isfinite(nxt):
            self._push(nxt, _TICK, slot.index, slot)
