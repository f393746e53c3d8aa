"""Is the newest costmap good enough to act on? A map that fell behind (CPU pressure, a lost cloud) is
stale: the command gate waits for a fresh one, and the global planner's "no path" on it is not evidence
that the goal is unreachable."""

from __future__ import annotations

import math

import numpy as np

from stack.core import Costmap


def map_staleness(costmap: Costmap | None, age_s: float, xy: tuple[float, float], timeout_s: float) -> str:
    """Why ``costmap`` (of a map ``age_s`` seconds old) is stale for a robot at ``xy`` (odom, m): ``""`` when
    it is fresh (at most ``timeout_s`` old) and contains the robot, else a short reason for ``/status``
    (``"no map"``, ``"map 1.3 s old"``, ``"robot outside the map"``). The global planner asks about the
    global costmap it plans on, the local planner and the command gate about the local one."""
    if costmap is None or not math.isfinite(age_s):
        return "no map"
    if age_s > timeout_s:
        return f"map {age_s:.1f} s old"
    ij = costmap.world_to_cell(np.array([[float(xy[0]), float(xy[1])]]))
    if not bool(costmap.in_bounds(ij)[0]):
        return "robot outside the map"
    return ""
