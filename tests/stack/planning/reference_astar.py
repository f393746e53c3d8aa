"""A reference grid A* for the tests: a plain heap search written independently of the compiled one."""

from __future__ import annotations

import heapq
import math

import numpy as np

_SQRT2 = math.sqrt(2.0)


def astar_grid_heap(
    cost: np.ndarray,
    start: tuple[int, int],
    goal: tuple[int, int],
    *,
    tie_breaking: float = 0.0,
    max_expansions: int = 10_000_000,
) -> tuple[list[tuple[int, int]] | None, float, int]:
    """Pure-Python heap A* on the same graph as :func:`stack.planning.astar_grid`: an independent cross-check.

    The octile heuristic is inflated by ``1 + tie_breaking`` (cost within that factor of the optimum).
    Returns (cells or None, path cost, number of expanded cells).
    """
    ny, nx = cost.shape
    w = nx + 2
    pad = np.full((ny + 2, w), np.inf)
    pad[1:-1, 1:-1] = cost
    finite = np.isfinite(pad)
    neutral = float(np.min(pad[finite])) if finite.any() else 1.0
    s = (start[0] + 1) * w + start[1] + 1
    g_idx = (goal[0] + 1) * w + goal[1] + 1
    # Octile heuristic in neutral-cost units, slightly inflated to break ties towards the goal.
    gi, gj = goal[0] + 1, goal[1] + 1
    di = np.abs(np.arange(ny + 2) - gi)[:, None]
    dj = np.abs(np.arange(w) - gj)[None, :]
    hgrid = neutral * (1.0 + tie_breaking) * (np.maximum(di, dj) + (_SQRT2 - 1.0) * np.minimum(di, dj))
    # memoryviews index like lists (Python floats out) without the copy of tolist().
    h = memoryview(np.ascontiguousarray(hgrid).ravel())
    c = memoryview(pad.ravel())
    # Diagonal entry costs indexed by the cell left (inf when a corner cell is impassable: no corner cutting).
    diag_offsets = (w + 1, w - 1, -w + 1, -w - 1)
    diag_costs = []
    for off in diag_offsets:
        di_, dj_ = (1 if off > 0 else -1), (1 if off in (w + 1, -w + 1) else -1)
        dc = np.full_like(pad, np.inf)
        core = (slice(1, -1), slice(1, -1))
        tgt = pad[1 + di_ : pad.shape[0] - 1 + di_, 1 + dj_ : w - 1 + dj_]
        ca = pad[1 + di_ : pad.shape[0] - 1 + di_, 1:-1]
        cb = pad[1:-1, 1 + dj_ : w - 1 + dj_]
        dc[core] = np.where(np.isfinite(ca) & np.isfinite(cb), tgt * _SQRT2, np.inf)
        diag_costs.append(memoryview(dc.ravel()))
    d0, d1, d2, d3 = diag_costs
    o0, o1, o2, o3 = diag_offsets
    inf = math.inf
    n = len(c)
    g_arr = np.full(n, np.inf)
    parent_arr = np.full(n, -1, dtype=np.int64)
    g = memoryview(g_arr)
    parent = memoryview(parent_arr)
    g[s] = 0.0
    heap = [(h[s], s)]
    push, pop = heapq.heappush, heapq.heappop
    expanded = 0
    while heap:
        f, u = pop(heap)
        gu = g[u]
        if f > gu + h[u] + 1e-9:
            continue  # stale heap entry
        if u == g_idx:
            break
        expanded += 1
        if expanded > max_expansions:
            return None, inf, expanded
        for v, cv in (
            (u + 1, c[u + 1]),
            (u - 1, c[u - 1]),
            (u + w, c[u + w]),
            (u - w, c[u - w]),
            (u + o0, d0[u]),
            (u + o1, d1[u]),
            (u + o2, d2[u]),
            (u + o3, d3[u]),
        ):
            if cv == inf:
                continue
            ng = gu + cv
            if ng < g[v]:
                g[v] = ng
                parent[v] = u
                push(heap, (ng + h[v], v))
    if g[g_idx] == inf:
        return None, inf, expanded
    cells = []
    v = g_idx
    while v != -1:
        cells.append((v // w - 1, v % w - 1))
        v = parent[v]
    cells.reverse()
    return cells, g[g_idx], expanded
