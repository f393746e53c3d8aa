"""Path smoothing by safe shortcuts: a straight segment replaces a stretch of the path only where it crosses
no impassable cell and no cell costlier than the worst one the stretch already crossed.

So the smoothed path never cuts through lethal (or inscribed) cells and never hugs obstacles more closely
than the A* path did; it only removes the 8-connected staircase.
"""

from __future__ import annotations

import math

import numpy as np

from stack.core.messages import INSCRIBED, UNKNOWN, Costmap


def _segment_cells(costmap: Costmap, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(K, 2) in-bounds (i, j) cells touched by samples every quarter cell along a -> b."""
    n = max(2, int(math.ceil(np.hypot(*(b - a)) / (0.25 * costmap.resolution))) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    ij = costmap.world_to_cell(a + t * (b - a))
    return ij[costmap.in_bounds(ij)]


def segment_max_cost(costmap: Costmap, cost: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Highest per-cell step cost (``inf`` = impassable) along the segment a -> b."""
    ij = _segment_cells(costmap, a, b)
    if len(ij) == 0:
        return math.inf
    return float(np.max(cost[ij[:, 0], ij[:, 1]]))


def smooth_path(costmap: Costmap, path: np.ndarray, *, cost: np.ndarray | None = None) -> np.ndarray:
    """Shortcut ``path`` (N, 2) metres; ``cost``: (ny, nx) step costs with ``inf`` where impassable
    (default: inscribed/lethal impassable, other values as they are). Returns the corner points (M, 2)."""
    path = np.asarray(path, dtype=float)
    if len(path) < 3:
        return path.copy()
    if cost is None:
        d = costmap.data
        cost = np.where((d >= INSCRIBED) & (d != UNKNOWN), np.inf, d.astype(float))
    ij = costmap.world_to_cell(path)
    ok = costmap.in_bounds(ij)
    along = np.full(len(path), math.inf)
    along[ok] = cost[ij[ok, 0], ij[ok, 1]]
    along[0] = min(along[0], np.min(along[1:]) if np.isfinite(along[1:]).any() else along[0])
    n = len(path)
    # segment_max_cost inlined (same samples and cells) without the per-call array plumbing.
    ox, oy = costmap.origin
    res = costmap.resolution
    ny, nx = cost.shape
    flat = cost.ravel()
    xs, ys = path[:, 0].tolist(), path[:, 1].tolist()

    def clear(a: int, b: int) -> bool:
        limit = float(along[a : b + 1].max())
        dx, dy = xs[b] - xs[a], ys[b] - ys[a]
        k = max(2, int(math.ceil(math.hypot(dx, dy) / (0.25 * res))) + 1)
        t = np.linspace(0.0, 1.0, k)
        j = np.floor((xs[a] + t * dx - ox) / res).astype(np.int64)
        i = np.floor((ys[a] + t * dy - oy) / res).astype(np.int64)
        ok = (i >= 0) & (i < ny) & (j >= 0) & (j < nx)
        if not ok.all():
            i, j = i[ok], j[ok]
            if len(i) == 0:
                return math.inf <= limit + 1e-9
        return float(flat[i * nx + j].max()) <= limit + 1e-9

    out = [path[0]]
    a = 0
    while a < n - 1:
        # Exponential then binary search for a far visible point (visibility is nearly monotone).
        step, good = 1, a + 1
        while good + step < n and clear(a, good + step):
            good += step
            step *= 2
        lo, hi = good, min(n - 1, good + step)
        if hi == n - 1 and hi > lo and clear(a, hi):
            lo = hi
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if clear(a, mid):
                lo = mid
            else:
                hi = mid
        a = lo
        out.append(path[a])
    return np.asarray(out)
