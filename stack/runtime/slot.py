"""One stage's runtime record: what it has seen, how it performs, whether it is healthy.

Both runners drive stages through :meth:`StageSlot.execute`, so triggering, command application, error
handling and measurements are identical; they differ only in *when* a tick happens and *when* the outputs
become visible.
"""

from __future__ import annotations

import logging
import time
import traceback
from dataclasses import replace
from typing import Any

from stack.runtime.mailbox import Bus, Mailbox
from stack.runtime.stage import Inputs, Stage
from stack.runtime.stats import StageHealth, StageMeter, wall

log = logging.getLogger(__name__)


class StageSlot:
    """Runtime state the runner keeps for one stage."""

    def __init__(self, stage: Stage, index: int):
        self.stage = stage
        self.index = index
        self.meter = StageMeter()
        self.health = StageHealth()
        self._seen: dict[str, int] = {}
        # the stepped runner's tick grid: tick k at round(base + k * period, 9), reset when the rate changes
        self.tick_base = 0.0
        self.tick_k = 0
        self.tick_period: float | None = None
        #: CPU seconds (this thread's) of the last step that ran
        self.last_cpu_s = 0.0

    def seen(self, name: str) -> int:
        """The version of input ``name`` this stage last stepped on (0 before)."""
        return self._seen.get(name, 0)

    def stale_trigger(self, bus: Bus) -> Mailbox | None:
        """The trigger mailbox to wait on when the stage has exactly one trigger and it has not changed
        since the last step (None otherwise: step now)."""
        triggers = self.stage.triggers()
        if len(triggers) != 1:
            return None
        box = bus[triggers[0]]
        return box if box.version <= self.seen(box.name) else None

    def next_tick(self, t: float, period: float) -> float:
        """The next tick time on a fixed grid (no float drift; equal nominal times compare equal)."""
        if self.tick_period != period:
            self.tick_base, self.tick_k, self.tick_period = t, 0, period
        self.tick_k += 1
        return round(self.tick_base + self.tick_k * period, 9)

    @property
    def name(self) -> str:
        return self.stage.name

    def execute(self, bus: Bus, t: float) -> tuple[dict[str, Any] | None, float]:
        """One tick at runner time ``t``: apply queued commands, skip when no trigger input changed,
        else step. Returns (outputs, wall seconds spent); outputs None when the step was skipped, a possibly
        empty dict when it ran (its CPU seconds in ``last_cpu_s``). Exceptions propagate to the runner."""
        stage = self.stage
        stage.apply_pending(t)
        samples = {name: bus[name].latest() for name in stage.inputs}
        fresh = frozenset(n for n, s in samples.items() if s is not None and s.version > self._seen.get(n, 0))
        triggers = stage.triggers()
        if triggers and not (fresh & set(triggers)):
            self.meter.tick()
            return None, 0.0
        for n, s in samples.items():
            if s is not None:
                self._seen[n] = s.version
        t0, c0 = wall(), time.thread_time()
        try:
            out = stage.step(Inputs(samples, t, fresh), t)
        finally:
            self.last_cpu_s = time.thread_time() - c0
        spent = wall() - t0
        out = {k: v for k, v in (out or {}).items() if v is not None}
        self.meter.record(t, spent, bool(out))
        if self.health.state != "running":
            self.health = replace(self.health, state="running")
        return out, spent

    def fail(self, t: float, exc: BaseException) -> None:
        """Record a failure (logged with its traceback)."""
        msg = f"{type(exc).__name__}: {exc}"
        if msg[:500] == self.health.last_error:  # the same failure again: no second traceback
            log.warning("stage %s failed again at t=%.2f: %s", self.name, t, msg)
        else:
            log.error("stage %s failed at t=%.2f: %s\n%s", self.name, t, msg, traceback.format_exc())
        self.health = StageHealth("failed", self.health.errors + 1, msg[:500], t)

    def restart(self) -> None:
        """Reset the stage after a failure (a failure during reset keeps it failed)."""
        self._seen.clear()
        self.stage.reset()

    def summary(self, now: float) -> dict[str, Any]:
        """Measurements + health + the stage's own info, as plain data."""
        out = self.meter.summary(now)
        out.update(
            state=self.health.state,
            errors=self.health.errors,
            last_error=self.health.last_error or None,
            rate_hz=round(self.stage.rate_hz(), 3),
            config_version=self.stage.config_version,
        )
        out.update(self.stage.info())
        return out
