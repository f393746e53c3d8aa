"""Hand-over from DDS threads to a stage: one thread-safe slot per subscribed topic.

A DDS reader calls :meth:`TopicInbox.put` on its own thread; the stage takes what arrived on its next step.
Sensor topics keep only their newest sample (a stage that steps slower than a sensor publishes the newest
one, as the replay source does); ``depth > 1`` keeps a short queue for topics where every message counts
(tf: each message may carry other edges). Receive times are ``time.monotonic()`` seconds, so staleness
never depends on the robot's clock.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Received:
    """One message and when it arrived (``time.monotonic()`` s)."""

    msg: Any
    mono: float


class TopicInbox:
    """Newest (or the last ``depth``) messages of one topic, plus receive statistics.

    ``received``: every message put; ``replaced``: messages overwritten before the stage took them (a slow
    stage, not a loss on the wire); :meth:`rate_hz`: receive rate over the last ``rate_window_s``."""

    def __init__(self, topic: str, msg_type: str, *, depth: int = 1, rate_window_s: float = 3.0) -> None:
        if depth < 1:
            raise ValueError("depth must be at least 1")
        self.topic = topic
        self.msg_type = msg_type
        self.rate_window_s = rate_window_s
        self._lock = threading.Lock()
        self._pending: deque[Received] = deque(maxlen=depth)
        self._arrivals: deque[float] = deque(maxlen=1000)
        self.received = 0
        self.replaced = 0
        self.last_mono: float | None = None

    def put(self, msg: Any, mono: float) -> None:
        """Store one message (called from a DDS thread)."""
        with self._lock:
            if len(self._pending) == self._pending.maxlen:
                self.replaced += 1
            self._pending.append(Received(msg, mono))
            self._arrivals.append(mono)
            self.received += 1
            self.last_mono = mono

    def take(self) -> list[Received]:
        """What arrived since the last call, oldest first (at most ``depth``)."""
        with self._lock:
            out = list(self._pending)
            self._pending.clear()
        return out

    def rate_hz(self, now: float | None = None) -> float:
        """Messages per second received over the last ``rate_window_s`` (0 when fewer than two)."""
        now = time.monotonic() if now is None else now
        with self._lock:
            recent = [m for m in self._arrivals if now - m <= self.rate_window_s]
        if len(recent) < 2:
            return 0.0
        span = max(now - recent[0], recent[-1] - recent[0])
        return (len(recent) - 1) / span if span > 0 else 0.0

    def age_s(self, now: float | None = None) -> float | None:
        """Seconds since the newest message arrived (None before the first)."""
        if self.last_mono is None:
            return None
        return (time.monotonic() if now is None else now) - self.last_mono
