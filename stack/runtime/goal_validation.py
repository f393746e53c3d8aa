"""Goal validation at the one place every goal passes (``NavStack.set_goal`` / ``start_mission``).

A goal is refused before it reaches a stage when a coordinate is not a finite number or the point lies
outside the global map (the only grid the global planner can plan on) by more than
``safety.goal_map_margin_m``. The error names the field (``x``, ``waypoints.2.y``...), so REST turns it
into a 422 and the viewer shows it.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any


class GoalRejected(ValueError):
    """A goal the stack refuses: ``field`` is the offending coordinate, ``reason`` says why."""

    def __init__(self, field: str, reason: str):
        self.field = field
        self.reason = reason
        super().__init__(f"{field}: {reason}")


@dataclass(frozen=True)
class MapExtent:
    """An axis-aligned square in odom (metres): ``[x0, x1) x [y0, y1)``."""

    x0: float
    y0: float
    x1: float
    y1: float

    @classmethod
    def around(cls, center: tuple[float, float], length: float) -> MapExtent:
        """The square of side ``length`` centred on ``center``."""
        half = length / 2.0
        return cls(center[0] - half, center[1] - half, center[0] + half, center[1] + half)

    @classmethod
    def of_costmap(cls, costmap: Any) -> MapExtent:
        """The area a ``stack.core.Costmap`` covers."""
        ny, nx = costmap.data.shape
        ox, oy = costmap.origin
        return cls(ox, oy, ox + nx * costmap.resolution, oy + ny * costmap.resolution)

    def describe(self) -> str:
        return f"x in [{self.x0:.1f}, {self.x1:.1f}], y in [{self.y0:.1f}, {self.y1:.1f}] m"


def _finite(field: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise GoalRejected(field, f"must be a number, got {type(value).__name__}")
    v = float(value)
    if not math.isfinite(v):
        raise GoalRejected(field, f"must be a finite number, got {v}")
    return v


def check_goal(
    x: Any, y: Any, extent: MapExtent | None, *, margin: float = 0.0, prefix: str = ""
) -> tuple[float, float]:
    """``(x, y)`` as floats, or ``GoalRejected`` naming ``prefix + "x"`` / ``"y"``.

    ``extent``: the global map's area (None skips the extent test); ``margin``: how far outside it (m) a
    goal may still lie.
    """
    fx, fy = _finite(prefix + "x", x), _finite(prefix + "y", y)
    if extent is None:
        return fx, fy
    inside = f"the global map covers {extent.describe()} (margin {margin:g} m)"
    if not extent.x0 - margin <= fx <= extent.x1 + margin:
        raise GoalRejected(prefix + "x", f"{fx:g} is outside the global map: {inside}")
    if not extent.y0 - margin <= fy <= extent.y1 + margin:
        raise GoalRejected(prefix + "y", f"{fy:g} is outside the global map: {inside}")
    return fx, fy


def check_waypoints(
    waypoints: Sequence[Sequence[Any]], extent: MapExtent | None, *, margin: float = 0.0
) -> tuple[tuple[float, float], ...]:
    """Every waypoint checked as :func:`check_goal` (fields ``waypoints.<i>.x``); at least one."""
    if len(waypoints) == 0:
        raise GoalRejected("waypoints", "a mission needs at least one waypoint")
    out = []
    for i, wp in enumerate(waypoints):
        if len(wp) != 2:
            raise GoalRejected(f"waypoints.{i}", "a waypoint is (x, y)")
        out.append(check_goal(wp[0], wp[1], extent, margin=margin, prefix=f"waypoints.{i}."))
    return tuple(out)
