"""Arming and the operator's stop: the commands the command gate takes, and the state it publishes.

A robot whose arming is required does not move until an operator arms it; a stop (or a lapsed deadman
heartbeat while armed) disarms it, and it takes another arm to move again. Whether arming is required is
``safety.require_arm``, or, when that is None, the source's choice (:func:`arming_required`): a live robot
needs it, the simulator and a replay do not (they start armed, so the benchmark and the simulator console
drive as they always did; a stop still disarms them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from stack.config import StackConfig

#: Sources on which the robot must be armed before it moves when ``safety.require_arm`` is None.
ARMED_SOURCES = frozenset({"ros2"})
#: The deadman's timeout (s) when arming is required and ``safety.heartbeat_timeout_s`` is None.
DEFAULT_ARMED_HEARTBEAT_S = 1.0


@dataclass(frozen=True)
class Arm:
    """Arm the robot: the gate passes commands again (arming counts as a heartbeat renewal)."""


@dataclass(frozen=True)
class Disarm:
    """Disarm the robot: zero on the gate's next tick; ``reason`` is shown in ``/status`` ``drive``."""

    reason: str = "operator_stop"


@dataclass(frozen=True)
class DriveStatus:
    """The gate's arming state, published on ``drive`` when it changes.

    ``required``: arming is required on this run; ``armed``: the gate passes commands; ``reason``: why it is
    disarmed (``not_armed`` before the first arm, ``operator_stop``, ``heartbeat_lapsed``, ...), None while
    armed; ``armed_t``: runner time of the last arm (the deadman counts from it or the newest heartbeat,
    whichever is later; -inf when the robot started armed); ``heartbeat_timeout_s``: the deadman in force
    (None: none)."""

    t: float
    required: bool
    armed: bool
    reason: str | None
    armed_t: float = -math.inf
    heartbeat_timeout_s: float | None = None


def arming_required(config: StackConfig) -> bool:
    """``safety.require_arm``, else whether the source is one of :data:`ARMED_SOURCES`."""
    required = config.safety.require_arm
    return config.source.kind in ARMED_SOURCES if required is None else required


def deadman_timeout(config: StackConfig) -> float | None:
    """The heartbeat timeout in force (s): ``safety.heartbeat_timeout_s``, else
    :data:`DEFAULT_ARMED_HEARTBEAT_S` when arming is required, else None (no deadman)."""
    timeout = config.safety.heartbeat_timeout_s
    if timeout is None and arming_required(config):
        return DEFAULT_ARMED_HEARTBEAT_S
    return timeout
