"""Latest-value mailboxes: the only thing stages share.

A writer replaces the value; readers always see the newest one (older values are dropped, never queued),
so a slow reader can never stall a fast writer.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Sample:
    """One published value: ``stamp`` is the runner-clock time (s) of the step that produced it,
    ``version`` counts the puts into this mailbox (1 for the first)."""

    value: Any
    stamp: float
    version: int


class Mailbox:
    """A thread-safe latest-value slot."""

    def __init__(self, name: str):
        self.name = name
        self._cond = threading.Condition()
        self._sample: Sample | None = None

    def put(self, value: Any, stamp: float) -> Sample:
        """Replace the value; wakes every waiter."""
        with self._cond:
            version = 1 if self._sample is None else self._sample.version + 1
            self._sample = Sample(value, float(stamp), version)
            self._cond.notify_all()
            return self._sample

    def latest(self) -> Sample | None:
        """The newest sample, or None before the first put."""
        with self._cond:
            return self._sample

    @property
    def version(self) -> int:
        """Number of puts so far (0 before the first)."""
        with self._cond:
            return 0 if self._sample is None else self._sample.version

    def wait_newer(self, version: int, timeout: float) -> Sample | None:
        """Block until the version exceeds ``version`` (or ``timeout`` s); the newest sample or None."""
        with self._cond:
            self._cond.wait_for(lambda: self._sample is not None and self._sample.version > version, timeout)
            return self._sample


class Bus:
    """Named mailboxes, created on first use."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._boxes: dict[str, Mailbox] = {}

    def __getitem__(self, name: str) -> Mailbox:
        with self._lock:
            box = self._boxes.get(name)
            if box is None:
                box = self._boxes[name] = Mailbox(name)
            return box

    def latest(self, name: str) -> Any:
        """The newest value in ``name`` (None when nothing was published)."""
        sample = self[name].latest()
        return None if sample is None else sample.value

    def names(self) -> list[str]:
        with self._lock:
            return sorted(self._boxes)
