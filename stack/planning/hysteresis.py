"""Route hysteresis for the global planner (Nav2 / move_base practice, not in the paper).

Replanning at 1-5 Hz on a costmap that changes a little every cycle lets A* alternate between two routes of
nearly the same cost around an obstacle group; each switch turns the local planner around and the robot
oscillates in front of the group. The rule here: keep the current path while it is still valid (no
inscribed / lethal cell ahead of the robot on the newest costmap, the robot still near it, and, when the fresh
plan met the planner's ``min_clearance``, the same clearance along it) unless the fresh
plan is cheaper by a fraction ``switch_margin`` of the current path's remaining cost. Both costs are the same
line integral of A*'s step costs on the newest costmap (plus a straight neutral-cost leg from the path's end
to the goal), so a path's cost follows the map as it changes.
"""

from __future__ import annotations

import math

import numpy as np

from stack.core.messages import INSCRIBED, UNKNOWN, Costmap

#: m of the current path, from its start, searched for the vertex nearest the robot (the robot moves less
#: than this between two replans; a path that comes back near the robot later is not cut there).
PRUNE_WINDOW_M = 5.0


def prune_path(path: np.ndarray, robot_xy: tuple[float, float]) -> tuple[np.ndarray, float]:
    """The part of ``path`` (N, 2) from the vertex nearest ``robot_xy`` (searched within the first
    :data:`PRUNE_WINDOW_M` metres) on, and the robot's distance (m) to that vertex."""
    path = np.asarray(path, dtype=float)
    seg = np.hypot(*np.diff(path, axis=0).T) if len(path) > 1 else np.zeros(0)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    window = max(1, int(np.searchsorted(s, PRUNE_WINDOW_M, side="right")))
    d = np.hypot(path[:window, 0] - robot_xy[0], path[:window, 1] - robot_xy[1])
    k = int(np.argmin(d))
    return path[k:], float(d[k])


def _samples(path: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``step`` m along ``path`` (N, 2) (midpoints of equal sub-segments) and their lengths."""
    pts, lens = [], []
    for a, b in zip(path[:-1], path[1:], strict=True):
        L = float(math.hypot(*(b - a)))
        if L <= 0.0:
            continue
        n = max(1, int(math.ceil(L / step)))
        u = (np.arange(n) + 0.5) / n
        pts.append(a + u[:, None] * (b - a))
        lens.append(np.full(n, L / n))
    if not pts:
        return np.zeros((0, 2)), np.zeros(0)
    return np.concatenate(pts), np.concatenate(lens)


def _cells_ahead(
    costmap: Costmap, path: np.ndarray, robot_xy: tuple[float, float], escape_radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """The in-map cells (i, j arrays) under ``path`` (sampled every half cell), ignoring samples within
    ``escape_radius`` (m) of the robot."""
    pts, _ = _samples(path, 0.5 * costmap.resolution)
    pts = pts[np.hypot(pts[:, 0] - robot_xy[0], pts[:, 1] - robot_xy[1]) > escape_radius]
    ij = costmap.world_to_cell(pts)
    ok = costmap.in_bounds(ij)
    return ij[ok, 0], ij[ok, 1]


def path_valid(
    costmap: Costmap, path: np.ndarray, robot_xy: tuple[float, float], *, escape_radius: float = 0.0
) -> bool:
    """Whether ``path`` (N, 2) crosses no inscribed / lethal cell (sampled every half cell; unknown and
    out-of-map cells pass), ignoring cells within ``escape_radius`` (m) of the robot (it may stand in an
    inscribed zone it is leaving, as A*'s start does)."""
    path = np.asarray(path, dtype=float)
    if len(path) < 2:
        return len(path) == 1
    i, j = _cells_ahead(costmap, path, robot_xy, escape_radius)
    vals = costmap.data[i, j]
    return not bool(np.any((vals >= INSCRIBED) & (vals != UNKNOWN)))


def path_passable(
    cost: np.ndarray,
    costmap: Costmap,
    path: np.ndarray,
    robot_xy: tuple[float, float],
    *,
    escape_radius: float = 0.0,
) -> bool:
    """Whether ``path`` (N, 2) crosses only cells of finite step cost in ``cost`` (ny, nx, aligned with
    ``costmap``; e.g. the clearance-restricted costs), sampled every half cell, out-of-map samples and
    samples within ``escape_radius`` (m) of the robot ignored."""
    path = np.asarray(path, dtype=float)
    if len(path) < 2:
        return len(path) == 1
    i, j = _cells_ahead(costmap, path, robot_xy, escape_radius)
    return bool(np.all(np.isfinite(cost[i, j])))


def path_cost(
    cost: np.ndarray, costmap: Costmap, path: np.ndarray, goal_xy: tuple[float, float], *, neutral: float
) -> float:
    """Line integral of the step costs ``cost`` (ny, nx) (``inf`` = impassable, counted as the highest
    finite cost) along ``path`` (N, 2), plus ``neutral`` per metre from the path's end to ``goal_xy``:
    neutral-cost units times metres, like ``GlobalPlan.cost``. Cells outside the map cost ``neutral``."""
    path = np.asarray(path, dtype=float)
    rest = float(math.hypot(path[-1, 0] - goal_xy[0], path[-1, 1] - goal_xy[1])) if len(path) else 0.0
    pts, lens = _samples(path, 0.5 * costmap.resolution)
    if not len(pts):
        return neutral * rest
    finite = cost[np.isfinite(cost)]
    high = float(finite.max()) if finite.size else neutral
    ij = costmap.world_to_cell(pts)
    ok = costmap.in_bounds(ij)
    c = np.full(len(pts), neutral)
    c[ok] = cost[ij[ok, 0], ij[ok, 1]]
    c[~np.isfinite(c)] = high
    return float(np.sum(c * lens)) + neutral * rest


def prefer_current(current_cost: float, fresh_cost: float | None, switch_margin: float) -> bool:
    """Whether to keep the current path: the fresh plan is missing or not cheaper than
    ``(1 - switch_margin) * current_cost``."""
    if fresh_cost is None:
        return True
    return fresh_cost >= (1.0 - switch_margin) * current_cost
