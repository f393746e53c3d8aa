"""The robot's clock, for the header stamps the stack publishes and for reading stamps it receives.

Without ``use_sim_time`` it is the wall clock (what ROS 2 nodes stamp with). With it, it is the newest
``/clock`` (``rosgraph_msgs/Clock``) as ROS 2 defines sim time: the time does not run between two clock
messages. Staleness is never judged on it: receive times are monotonic (see :mod:`stack.runtime.inbox`).
"""

from __future__ import annotations

import threading
import time
from typing import Any


def _seconds(stamp: Any) -> float:
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


class RobotClock:
    """``at(mono)``: the robot's time at monotonic instant ``mono`` (None in sim time before any /clock)."""

    def __init__(self, use_sim_time: bool) -> None:
        self.use_sim_time = use_sim_time
        self._lock = threading.Lock()
        self._sim: tuple[float, float] | None = None  # (sim time, monotonic receive time)
        self.clock_messages = 0

    def on_clock(self, msg: Any, mono: float) -> None:
        """A ``/clock`` message received at ``mono`` (a DDS thread may call this)."""
        t = _seconds(msg.clock)
        with self._lock:
            if self._sim is None or t >= self._sim[0]:
                self._sim = (t, mono)
            self.clock_messages += 1

    def at(self, mono: float) -> float | None:
        """Robot time (s) at ``mono``: wall time then, or the sim time of the newest /clock before it (an
        instant before that /clock's receipt gets it minus the monotonic difference)."""
        if not self.use_sim_time:
            return time.time() - (time.monotonic() - mono)
        with self._lock:
            sim = self._sim
        if sim is None:
            return None
        t, at = sim
        return t - max(0.0, at - mono)

    def now(self) -> float | None:
        """Robot time now."""
        return self.at(time.monotonic())
