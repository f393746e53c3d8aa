"""Threaded runner: one thread per stage at wall-clock rates (the service).

Each thread ticks its stage on a fixed grid of deadlines (a late tick is skipped, never bursted), so a
slow stage lowers its own output frequency without delaying the others. A triggered stage (perception
on scans, mapping on clouds) whose input has not changed at its deadline waits for that input, so new data
is processed as it lands rather than up to one period later. The runner's clock (``now()``, seconds since
start) stamps every output. A stage that raises is logged, reported in its health (the
command gate then stops the robot) and restarted after ``runner.restart_backoff_s``.

A watchdog thread (``stack.runtime.watchdog``) marks a stage slow or stalled from outside its thread, so a
step that never returns is reported (and the robot stopped) even though the thread cannot be killed; when
the command gate itself stalls, the watchdog publishes the zero command in its place. The thresholds are
the stop timing table in ``docs/ARCHITECTURE.md`` ("Stopping").
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

from stack.config import StackConfig
from stack.core import VelocityCommand
from stack.runtime.commands import RunnerCommands
from stack.runtime.mailbox import Bus
from stack.runtime.observer import Observable
from stack.runtime.slot import StageSlot
from stack.runtime.stage import Stage
from stack.runtime.stats import HealthSnapshot, StageHealth
from stack.runtime.watchdog import Watchdog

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
        self.watchdog = Watchdog([s.name for s in self.slots])
        self._watch_thread: threading.Thread | None = None

    # -- public API -------------------------------------------------------------------------------
    def now(self) -> float:
        """Runner clock: seconds since ``start()``."""
        return time.monotonic() - self._t0

    @property
    def running(self) -> bool:
        return any(t.is_alive() for t in self._threads)

    @property
    def all_alive(self) -> bool:
        """Whether every stage has its thread and every thread is alive (a started, whole runner)."""
        return len(self._threads) == len(self.slots) and all(t.is_alive() for t in self._threads)

    def stats(self) -> dict[str, dict[str, Any]]:
        """Per-stage measured output frequency, latency (wall ms), health; ``timing`` (``ok`` / ``slow`` /
        ``stalled``) and ``busy_s`` from the watchdog, and ``state`` says ``stalled`` for a running stage
        stuck in a step (a slow stage is still ``running``)."""
        now = self.now()
        out = {}
        for s in self.slots:
            summary = s.summary(now)
            summary.update(self.watchdog.summary(s.name, now))
            if summary["state"] in ("starting", "running") and summary["timing"] == "stalled":
                summary["state"] = "stalled"
            out[s.name] = summary
        return out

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
        self._watch_thread = threading.Thread(target=self._watch_loop, name="stage-watchdog", daemon=True)
        self._watch_thread.start()

    def stop(self, *, timeout: float = 10.0) -> None:
        """Signal every thread and join them (each finishes its current step first). ``timeout`` bounds
        the whole stop: a stage stuck in a step is left behind (a daemon thread) with a warning."""
        self._stop.set()
        deadline = time.monotonic() + timeout
        for th in [*self._threads, self._watch_thread]:
            if th is None:
                continue
            th.join(max(0.0, deadline - time.monotonic()))
            if th.is_alive():
                log.warning("thread %s did not stop within %.1f s", th.name, timeout)
        self._watch_thread = None
        for slot in self.slots:
            slot.health = StageHealth(
                "stopped", slot.health.errors, slot.health.last_error, slot.health.last_error_t
            )
        self._threads = []

    # -- internals --------------------------------------------------------------------------------
    def _publish_health(self) -> None:
        with self._health_lock:
            now = self.now()
            stages = {s.name: replace(s.health, timing=self.watchdog.timing(s.name)) for s in self.slots}
            self.bus["health"].put(HealthSnapshot(now, stages), now)

    def _watch_loop(self) -> None:
        while not self._stop.wait(1.0 / self.config.safety.watchdog_hz):
            try:
                self.check_stages()
            except Exception:  # noqa: BLE001 - the watchdog must outlive any bug in one check
                log.exception("stage watchdog check failed")

    def check_stages(self) -> dict[str, str]:
        """Classify every stage now (the watchdog thread's work); publish health when a timing changed,
        and a zero command while the stage that writes ``cmd`` is stalled. Returns the timings."""
        now = self.now()
        safety = self.config.safety
        changed = False
        timings: dict[str, str] = {}
        for slot in self.slots:
            before = self.watchdog.timing(slot.name)
            triggers = slot.stage.triggers()
            timing = self.watchdog.check(
                slot.name,
                now,
                period_s=1.0 / max(slot.stage.rate_hz(), 1e-6),
                trigger_version=self.bus[triggers[0]].version if len(triggers) == 1 else None,
                safety=safety,
                active=slot.health.state in ("starting", "running"),
                work_period_s=slot.stage.work_period_s(),
            )
            timings[slot.name] = timing
            if timing != before:
                changed = True
                level = logging.WARNING if "stalled" in (before, timing) else logging.INFO
                log.log(level, "stage %s: %s -> %s", slot.name, before, timing)
            if timing == "stalled" and "cmd" in slot.stage.outputs:
                self.publish("cmd", VelocityCommand(now, 0.0, 0.0, f"stage_stalled:{slot.name}"), now)
        if changed:
            self._publish_health()
        return timings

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
            self.watchdog.begin(slot.name, t)
            step_s = None
            try:
                out, spent = slot.execute(self.bus, t)
                step_s = spent if out is not None else None
            except Exception as exc:  # noqa: BLE001 - failures are reported and the stage restarted
                self.watchdog.end(slot.name, self.now(), None)
                slot.fail(t, exc)
                self._publish_health()
                if self._stop.wait(backoff):
                    break
                self.watchdog.begin(slot.name, self.now())
                try:
                    slot.restart()
                    slot.health = StageHealth(
                        "starting", slot.health.errors, slot.health.last_error, slot.health.last_error_t
                    )
                except Exception as exc2:  # noqa: BLE001
                    slot.fail(self.now(), exc2)
                self.watchdog.end(slot.name, self.now(), None)
                self._publish_health()
                next_t = self.now()
                continue
            self.watchdog.end(slot.name, self.now(), step_s)
            if out is not None:
                self._notify_step(slot.name, t, out, slot.last_cpu_s)
            for name, value in (out or {}).items():
                self.bus[name].put(value, t)
                self._notify_publish(name, value, t)
            if not was_running and slot.health.state == "running":
                self._publish_health()
            period = 1.0 / max(slot.stage.rate_hz(), 1e-6)
            next_t = max(next_t + period, self.now())  # overran: skip the missed ticks
