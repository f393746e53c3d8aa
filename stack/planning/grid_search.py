"""Exact grid A* run in compiled code: Dijkstra (``scipy.sparse.csgraph``) on A*'s reduced edge costs.

With a consistent heuristic ``h``, A* is Dijkstra on the edge costs ``w(u, v) - h(u) + h(v)`` (all >= 0);
Dijkstra's ``limit`` then stops it where A* would (f = g + h beyond a bound ``U`` on the optimal cost). Every
path of cost <= ``U`` stays inside the octile ellipse ``h_min * (oct(s, v) + oct(v, g)) <= U``, so the graph
is built (vectorised, fixed 8 slots per cell) only on that ellipse. When the goal is not reached within
``U`` the bound grows and the search repeats; a reached goal is the exact optimum of the full grid.

The graph is the one of :func:`stack.planning.astar.astar_grid`: 8-connected, entering a cell costs its
value (times sqrt(2) diagonally), ``inf`` cells are impassable and a diagonal move needs both corner cells
passable.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

_SQRT2 = math.sqrt(2.0)
#: (di, dj, step length) of the 8 moves.
_MOVES = tuple((di, dj, _SQRT2 if di and dj else 1.0) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj)


def octile(di: np.ndarray, dj: np.ndarray) -> np.ndarray:
    """Octile distance (cells) of offsets ``di``, ``dj``."""
    a, b = np.abs(di), np.abs(dj)
    return np.maximum(a, b) + (_SQRT2 - 1.0) * np.minimum(a, b)


def _ellipse_box(
    shape: tuple[int, int], s: tuple[int, int], g: tuple[int, int], budget: float
) -> tuple[int, int, int, int, np.ndarray]:
    """Bounding box (ilo, ihi, jlo, jhi) and mask of cells with oct(s, v) + oct(v, g) <= ``budget`` cells."""
    ny, nx = shape
    # Chebyshev <= octile gives a conservative box first, tightened on the exact mask.
    ci, cj = (s[0] + g[0]) / 2.0, (s[1] + g[1]) / 2.0
    ilo, ihi = max(0, int(math.floor(ci - budget / 2.0))), min(ny, int(math.ceil(ci + budget / 2.0)) + 1)
    jlo, jhi = max(0, int(math.floor(cj - budget / 2.0))), min(nx, int(math.ceil(cj + budget / 2.0)) + 1)
    ii = np.arange(ilo, ihi)[:, None]
    jj = np.arange(jlo, jhi)[None, :]
    inside = octile(ii - s[0], jj - s[1]) + octile(ii - g[0], jj - g[1]) <= budget + 1e-9
    rows, cols = np.flatnonzero(inside.any(axis=1)), np.flatnonzero(inside.any(axis=0))
    i0, i1, j0, j1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    return ilo + i0, ilo + i1, jlo + j0, jlo + j1, inside[i0:i1, j0:j1]


def _limited_search(
    pad: np.ndarray,
    s: tuple[int, int],
    g: tuple[int, int],
    hmin: float,
    bound: float,
) -> tuple[list[tuple[int, int]] | None, int]:
    """One Dijkstra on reduced costs inside the ellipse of ``bound``; (cells or None, settled cells).

    ``pad``: the cost grid with a border of ``inf`` (cell (i, j) at pad[i + 1, j + 1]). The nodes are the
    ellipse's box and a ring of neighbours around it (flat indices); moves that are not allowed get an
    ``inf`` weight (Dijkstra never relaxes them), so every node has exactly 8 slots and no compaction.
    """
    ny, nx = pad.shape[0] - 2, pad.shape[1] - 2
    ilo, ihi, jlo, jhi, inside = _ellipse_box((ny, nx), s, g, bound / hmin)
    hs, ws = ihi - ilo, jhi - jlo
    sub = pad[ilo : ihi + 2, jlo : jhi + 2]  # the box and a ring of true neighbours
    big_w = ws + 2
    ii = np.arange(ilo - 1, ihi + 1)[:, None]
    jj = np.arange(jlo - 1, jhi + 1)[None, :]
    # Slightly deflated heuristic: every reduced cost is then > 0 despite rounding (still admissible).
    h = (hmin * (1.0 - 1e-9)) * octile(ii - g[0], jj - g[1])
    outside = np.ones(sub.shape, dtype=bool)
    outside[1:-1, 1:-1] = ~inside
    enter = sub + h  # cost of entering a cell plus its heuristic; inf when impassable or outside
    enter[outside] = np.inf
    enter_diag = sub * _SQRT2 + h
    enter_diag[outside] = np.inf
    corner = np.where(np.isfinite(sub), 0.0, np.inf)  # a diagonal needs both corner cells passable
    n = sub.size
    weights = np.full((hs + 2, big_w, 8), np.inf)
    hc = h[1:-1, 1:-1]
    for k, (di, dj, _) in enumerate(_MOVES):
        view = (slice(1 + di, 1 + di + hs), slice(1 + dj, 1 + dj + ws))
        out = weights[1:-1, 1:-1, k]
        if di and dj:  # contiguous temporaries, one strided write per move
            tmp = enter_diag[view] + corner[1 + di : 1 + di + hs, 1:-1]
            tmp += corner[1:-1, 1 + dj : 1 + dj + ws]
            np.subtract(tmp, hc, out=out)
        else:
            np.subtract(enter[view], hc, out=out)
    offsets = np.array([di * big_w + dj for di, dj, _ in _MOVES], dtype=np.int32)
    targets = np.arange(n, dtype=np.int32)[:, None] + offsets[None, :]
    np.clip(targets, 0, n - 1, out=targets)  # only the ring's (inf) slots leave the box
    graph = csr_matrix(
        (weights.ravel(), targets.ravel(), np.arange(0, 8 * n + 1, 8, dtype=np.int32)), shape=(n, n)
    )
    src = (s[0] - ilo + 1) * big_w + (s[1] - jlo + 1)
    dst = (g[0] - ilo + 1) * big_w + (g[1] - jlo + 1)
    limit = bound - float(h[s[0] - ilo + 1, s[1] - jlo + 1])
    dist, pred = dijkstra(
        graph, directed=True, indices=src, limit=limit * (1.0 + 1e-9) + 1e-6, return_predecessors=True
    )
    settled = int(np.count_nonzero(np.isfinite(dist)))
    if not np.isfinite(dist[dst]):
        return None, settled
    cells = []
    v = dst
    while v >= 0:
        cells.append((ilo - 1 + v // big_w, jlo - 1 + v % big_w))
        v = int(pred[v])
    cells.reverse()
    return cells, settled


def cells_cost(cost: np.ndarray, cells: list[tuple[int, int]]) -> float:
    """Sum of the entry costs (sqrt(2) times on diagonals) along an 8-connected cell path."""
    arr = np.asarray(cells, dtype=np.int64)
    if len(arr) < 2:
        return 0.0
    diag = np.abs(np.diff(arr, axis=0)).sum(axis=1) == 2
    return float(np.sum(np.where(diag, _SQRT2, 1.0) * cost[arr[1:, 0], arr[1:, 1]]))


def reduced_cost_astar(
    cost: np.ndarray,
    start: tuple[int, int],
    goal: tuple[int, int],
    *,
    first_excess_cells: float = 20.0,
    growth: float = 4.0,
    max_settled: int = 10_000_000,
) -> tuple[list[tuple[int, int]] | None, float, int]:
    """Exact A* (octile heuristic scaled by the cheapest step) via limited Dijkstra; see the module doc.

    The first bound is the heuristic cost plus ``first_excess_cells`` cheapest steps (the detour the first
    ellipse admits); its excess is multiplied by ``growth`` until the goal is reached or the ellipse covers
    the grid. Returns (cells start to goal or None, path cost, cells settled in all rounds).
    """
    ny, nx = cost.shape
    pad = np.full((ny + 2, nx + 2), np.inf)
    pad[1:-1, 1:-1] = cost
    finite = np.isfinite(cost)
    if not finite[goal]:
        return None, math.inf, 0
    hmin = float(cost[finite].min())
    h0 = hmin * float(octile(np.array(start[0] - goal[0]), np.array(start[1] - goal[1])))
    excess = max(first_excess_cells, 1.0) * hmin
    # Beyond this budget the ellipse holds the whole grid: the search is then plain (unbounded) Dijkstra.
    cover = hmin * 2.0 * float(octile(np.array(ny), np.array(nx)))
    settled_total = 0
    while True:
        bound = h0 + excess
        last = bound >= cover
        if last:
            bound = max(bound, float(np.sum(cost[finite])) * _SQRT2 + h0)  # no path is costlier
        cells, settled = _limited_search(pad, start, goal, hmin, bound)
        settled_total += settled
        if cells is not None:
            return cells, cells_cost(cost, cells), settled_total
        if last or settled_total > max_settled:
            return None, math.inf, settled_total
        excess *= growth
