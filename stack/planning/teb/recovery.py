"""Failure handling of the local planner: an oscillation detector on the issued commands and the recovery
sequence after repeated failures (shrink the horizon, then rotate in place or back up, then abort)."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Literal

import numpy as np

from stack.planning.teb.config import TEBConfig

RecoveryStage = Literal["none", "shrink_horizon", "rotate", "back_up", "retry", "aborted"]


class OscillationDetector:
    """Oscillating when, over the last ``oscillation_window`` commands, the mean speed and yaw rate are small
    (relative to the limits) while the yaw rate keeps changing sign (TEB's failure detector)."""

    def __init__(self, cfg: TEBConfig) -> None:
        self.cfg = cfg
        self._v: deque[float] = deque(maxlen=cfg.oscillation_window)
        self._w: deque[float] = deque(maxlen=cfg.oscillation_window)

    def clear(self) -> None:
        self._v.clear()
        self._w.clear()

    def update(self, v: float, omega: float) -> bool:
        """Record a command; returns whether the recent commands oscillate."""
        self._v.append(v / self.cfg.max_vel_x)
        self._w.append(omega / self.cfg.max_vel_theta)
        if len(self._v) < self._v.maxlen:
            return False
        w = np.asarray(self._w)
        signs = np.sign(w[np.abs(w) > 1e-3])
        flips = int(np.count_nonzero(np.diff(signs))) if len(signs) > 1 else 0
        return (
            abs(float(np.mean(self._v))) < self.cfg.oscillation_v_eps
            and abs(float(np.mean(w))) < self.cfg.oscillation_omega_eps
            and flips >= self.cfg.oscillation_sign_changes
        )


@dataclass
class RecoveryState:
    """Where the recovery sequence is: the stage, cycles spent in it, the failure that started it."""

    stage: RecoveryStage = "none"
    cycles: int = 0
    failures: int = 0
    reason: str = ""
    backed_up: float = 0.0

    def reset(self) -> None:
        self.stage, self.cycles, self.failures, self.reason, self.backed_up = "none", 0, 0, "", 0.0

    def on_failure(self, reason: str, cfg: TEBConfig) -> RecoveryStage:
        """Count a failed planning cycle and advance the sequence; returns the stage to apply now.

        none -> (``recovery_after_failures`` failures) shrink_horizon -> (``recovery_stage_cycles`` more
        failures) rotate -> back_up -> retry (planning, short horizon) -> a failure there: aborted. The motion
        stages are advanced by the planner (:meth:`next_motion_stage`); any successful cycle resets.
        """
        self.failures += 1
        self.reason = reason
        if not cfg.recovery_enabled or self.stage == "aborted":
            return self.stage
        if self.stage == "none":
            if self.failures >= cfg.recovery_after_failures:
                self.stage, self.cycles = "shrink_horizon", 0
        elif self.stage == "shrink_horizon":
            self.cycles += 1
            if self.cycles >= cfg.recovery_stage_cycles:
                self.stage, self.cycles = "rotate", 0
        elif self.stage == "retry":
            self.stage = "aborted"
        return self.stage

    def next_motion_stage(self) -> None:
        """The current motion stage is over: rotate -> back_up -> retry."""
        self.stage = "back_up" if self.stage == "rotate" else "retry"
        self.cycles = 0
        self.backed_up = 0.0
