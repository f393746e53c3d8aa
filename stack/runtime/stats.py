"""Per-stage measurements and health, shared by both runners (the paper's Table III, live)."""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

StageState = Literal["starting", "running", "failed", "stopped"]
#: How a running stage keeps time (threaded runner only; see ``stack.runtime.watchdog``): ``slow`` past
#: ``safety.slow_factor`` periods per step, ``stalled`` when a step has not returned for the stall time.
StageTiming = Literal["ok", "slow", "stalled"]


@dataclass(frozen=True)
class StageHealth:
    """A stage's health: ``state``, error count, the last error (message and runner time) and ``timing``
    (set by the threaded runner's watchdog; always ``ok`` in the stepped runner)."""

    state: StageState = "starting"
    errors: int = 0
    last_error: str = ""
    last_error_t: float | None = None
    timing: StageTiming = "ok"


@dataclass(frozen=True)
class HealthSnapshot:
    """Health of every stage, published on the ``health`` mailbox."""

    t: float
    stages: dict[str, StageHealth] = field(default_factory=dict)

    def failed(self) -> list[str]:
        return sorted(n for n, h in self.stages.items() if h.state == "failed")

    def stalled(self) -> list[str]:
        """Stages whose step has not returned within the stall time (the robot must stop)."""
        return sorted(n for n, h in self.stages.items() if h.timing == "stalled")

    def slow(self) -> list[str]:
        """Stages that step slower than ``safety.slow_factor`` periods (the robot slows down)."""
        return sorted(n for n, h in self.stages.items() if h.timing == "slow")


class StageMeter:
    """Output frequency (over a sliding window of runner time) and step latency of one stage."""

    def __init__(self, window_s: float = 3.0, max_samples: int = 400):
        self.window_s = window_s
        self._lock = threading.Lock()
        self._outputs: deque[float] = deque(maxlen=max_samples)
        self._latency: deque[float] = deque(maxlen=max_samples)
        self.steps = 0
        self.ticks = 0
        self.last_output_t: float | None = None

    def record(self, t: float, latency_s: float, produced: bool) -> None:
        with self._lock:
            self.ticks += 1
            if produced:
                self.steps += 1
                self._outputs.append(t)
                self._latency.append(latency_s)
                self.last_output_t = t

    def tick(self) -> None:
        with self._lock:
            self.ticks += 1

    def summary(self, now: float) -> dict[str, Any]:
        """``hz`` (outputs per second over the window), ``latency_ms`` median and p95, counts."""
        with self._lock:
            ts = [x for x in self._outputs if x >= now - self.window_s]
            lat = list(self._latency)[-len(ts) :] if ts else []
            steps, last = self.steps, self.last_output_t
        hz = 0.0
        if len(ts) >= 2 and now - ts[0] > 0:
            # n outputs spread over [ts[0], now]: (n - 1) intervals, unless the stage has gone silent
            hz = (len(ts) - 1) / max(ts[-1] - ts[0], 1e-9)
            if now - ts[-1] > 2.0 * (ts[-1] - ts[0]) / (len(ts) - 1):
                hz = len(ts) / max(now - ts[0], 1e-9)
        return {
            "hz": round(hz, 3),
            "latency_ms": round(float(np.median(lat)) * 1000.0, 3) if lat else None,
            "latency_p95_ms": round(float(np.percentile(lat, 95)) * 1000.0, 3) if lat else None,
            "steps": steps,
            "last_output_age_s": None if last is None else round(now - last, 3),
        }


def wall() -> float:
    """Monotonic wall clock (s) for latency measurements."""
    return time.perf_counter()
