"""Threaded runner: one thread per stage at wall-clock rates (the service).

Each thread ticks its stage on a fixed grid of deadlines (a late tick is skipped, never bursted), so a
slow stage lowers its own output frequency without delaying the others. A triggered stage (perception
on scans, mapping on clouds) whose input has not changed at its deadline waits for that input, so new data
is processed as it lands rather than up to one period later. The runner's clock (``now()``, seconds since
start) stamps every output. A stage that raises is logged, reported in its health (the
command gate then stops the robot) and restarted after ``runner.restart_backoff_s``.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Sequence
from typing import Any

from stack.config import StackConfig
from stack.runtime.commands import RunnerCommands
from stack.runtime.mailbox import Bus
from stack.runtime.observer import Observable
from stack.runtime.slot import StageSlot
from stack.runtime.stage import Stage
from stack.runtime.stats import HealthSnapshot, StageHealth

log = logging.getLogger(__name__)

#: Longest single wait for a triggered stage's input (s): bounds how long stop() can take to be noticed.
TRIGGER_WAIT_S = 0.1


class ThreadedRunner(RunnerCommands, Observable):
    """Schedules ``stages`` in threads. ``start()`` returns once every stage has finished ``setup()``
    (the ready handshake); ``stop()`` joins every thread. ``add_observer`` sees each step and publication,
    on the stage's thread (:mod:`stack.runtime.observer`)."""

    def __init__(self, stages: Sequence[Stage], config: StackConfig | None = None, *, bus: Bus | None = None):
        self.config = config or StackConfig()
        self.bus = bus or Bus()
        self.slots = [StageSlot(s, i) for i, s in enumerate(stages)]
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._ready: dict[str, threading.Event] = {}
        self._health_lock = threading.Lock()
        self._t0 = time.monotonic()

    # -- public API -------------------------------------------------------------------------------
    def now(self) -> float:
        """Runner clock: seconds since ``start()``."""
        return time.monotonic() - self._t0

    @property
    def running(self) -> bool:
        return any(t.is_alive() for t in self._threads)

    def stats(self) -> dict[str, dict[str, Any]]:
        """Per-stage measured output frequency, latency (wall ms), health."""
        now = self.now()
        return {s.name: s.summary(now) for s in self.slots}

    def start(self, *, timeout: float = 60.0) -> None:
        """Start one thread per stage and wait until each has set up (raises ``TimeoutError``)."""
        if self._threads:
            raise RuntimeError("runner already started")
        self._stop.clear()
        self._t0 = time.monotonic()
        for slot in self.slots:
            ready = self._ready[slot.name] = threading.Event()
            th = threading.Thread(
                target=self._loop, args=(slot, ready), name=f"stage-{slot.name}", daemon=True
            )
            self._threads.append(th)
            th.start()
        deadline = time.monotonic() + timeout
        for name, ready in self._ready.items():
            if not ready.wait(max(0.0, deadline - time.monotonic())):
                self.stop()
                raise TimeoutError(f"stage {name} did not become ready within {timeout} s")
        self._publish_health()

    def stop(self, *, timeout: float = 10.0) -> None:
        """Signal every thread and join them (each finishes its current step first)."""
        self._stop.set()
        for th in self._threads:
            th.join(timeout)
            if th.is_alive():
                log.warning("thread %s did not stop within %.1f s", th.name, timeout)
        for slot in self.slots:
            slot.health = StageHealth(
                "stopped", slot.health.errors, slot.health.last_error, slot.health.last_error_t
            )
        self._threads = []

    # -- internals --------------------------------------------------------------------------------
    def _publish_health(self) -> None:
        with self._health_lock:
            now = self.now()
            self.bus["health"].put(HealthSnapshot(now, {s.name: s.health for s in self.slots}), now)

    def _setup(self, slot: StageSlot) -> bool:
        try:
            slot.stage.now = self.now()
            slot.stage.setup()
            return True
        except Exception as exc:  # noqa: BLE001 - reported; the loop retries
            slot.fail(self.now(), exc)
            self._publish_health()
            return False

    def _loop(self, slot: StageSlot, ready: threading.Event) -> None:
        ok = self._setup(slot)
        ready.set()
        backoff = self.config.runner.restart_backoff_s
        while not ok and not self._stop.wait(backoff):
            ok = self._setup(slot)
        next_t = self.now()
        while not self._stop.is_set():
            wait = next_t - self.now()
            if wait > 0 and self._stop.wait(wait):
                break
            # a triggered stage whose input has not changed waits for it (bounded, so stop stays prompt)
            # instead of sleeping a whole period: a new scan is processed as soon as it lands
            box = slot.stale_trigger(self.bus)
            if box is not None:
                box.wait_newer(slot.seen(box.name), TRIGGER_WAIT_S)
            t = self.now()
            was_running = slot.health.state == "running"
            try:
                out, _ = slot.execute(self.bus, t)
            except Exception as exc:  # noqa: BLE001 - failures are reported and the stage restarted
                slot.fail(t, exc)
                self._publish_health()
                if self._stop.wait(backoff):
                    break
                try:
                    slot.restart()
                    slot.health = StageHealth(
                        "starting", slot.health.errors, slot.health.last_error, slot.health.last_error_t
                    )
                except Exception as exc2:  # noqa: BLE001
                    slot.fail(self.now(), exc2)
                self._publish_health()
                next_t = self.now()
                continue
            if out is not None:
                self._notify_step(slot.name, t, out, slot.last_cpu_s)
            for name, value in (out or {}).items():
                self.bus[name].put(value, t)
                self._notify_publish(name, value, t)
            if not was_running and slot.health.state == "running":
                self._publish_health()
            period = 1.0 / max(slot.stage.rate_hz(), 1e-6)
            next_t = max(next_t + period, self.now())  # overran: skip the missed ticks
