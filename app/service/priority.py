"""``ComputePriority``: the stack's compute threads at a lower OS priority than the operator-facing API.

On a CPU-bound robot (camera render, perception, CSF, mapping, TEB on two cores) the API waits for a CPU
like everything else, and ``GET /status`` took seconds. Linux schedules threads, and ``setpriority`` on a
thread id changes that thread only, so every thread of this process except the API's own (the uvicorn
loop, the snapshot publisher, the main thread, AnyIO's request workers) is given ``nice``; threads the
compute threads start later inherit it, and a periodic sweep catches threads started from anywhere else
(native pools of torch, onnxruntime, OpenMP). The front process keeps the priority it was started with.
Raising a priority again needs privileges, so a reniced thread stays reniced. No-op off Linux.
"""

from __future__ import annotations

import contextlib
import logging
import os
import threading

log = logging.getLogger(__name__)

KEEP_NAMES = ("MainThread", "uvicorn", "publisher", "front-requests", "renicer")
KEEP_PREFIXES = ("AnyIO worker",)
_TASKS = "/proc/self/task"


def supported() -> bool:
    """Whether per-thread priorities can be set here (Linux with ``/proc``)."""
    return hasattr(os, "setpriority") and os.path.isdir(_TASKS)


def _kept_ids() -> set[int]:
    ids = set()
    for th in threading.enumerate():
        if th.native_id is not None and (th.name in KEEP_NAMES or th.name.startswith(KEEP_PREFIXES)):
            ids.add(th.native_id)
    return ids


def renice_compute(nice: int) -> int:
    """Give every thread of this process but the API's ``nice`` (when lower now); the number changed."""
    if nice <= 0 or not supported():
        return 0
    keep = _kept_ids()
    changed = 0
    for name in os.listdir(_TASKS):
        tid = int(name)
        if tid in keep:
            continue
        with contextlib.suppress(OSError):  # the thread may have ended meanwhile
            if os.getpriority(os.PRIO_PROCESS, tid) < nice:
                os.setpriority(os.PRIO_PROCESS, tid, nice)
                changed += 1
    return changed


class ComputePriority:
    """A daemon thread that applies :func:`renice_compute` now and every ``every_s`` seconds."""

    def __init__(self, nice: int, every_s: float = 2.0):
        self.nice = nice
        self.every_s = every_s
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        """Renice now (returns after the first sweep), then keep sweeping in the background."""
        if self.nice <= 0 or not supported():
            return
        n = renice_compute(self.nice)
        log.info("stack compute threads at nice %d (%d threads)", self.nice, n)
        self._thread = threading.Thread(target=self._loop, name="renicer", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
            self._thread = None

    def _loop(self) -> None:
        while not self._stop.wait(self.every_s):
            renice_compute(self.nice)
