"""Slope post-processing (the reference's ``bSloopSmooth``, ``Cloth::movableFilter``).

On steep slopes a stiff cloth can stay hanging above the terrain. The reference takes every 4-connected
region of still-movable particles larger than 50 particles and pins to the terrain each particle reachable
from an already pinned neighbour through 4-neighbour steps whose terrain heights differ by less than the
step threshold (0.3 m in the reference).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

MIN_REGION = 50  # the reference's MAX_PARTICLE_FOR_POSTPROCESSIN: regions of at most 50 are left alone


def smooth_slopes(heights: np.ndarray, movable: np.ndarray, terrain: np.ndarray, step: float) -> int:
    """Pin, in place, the movable particles the reference's slope post-processing pins; returns how many."""
    labels, count = ndimage.label(movable)
    if count == 0:
        return 0
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    cand = (sizes > MIN_REGION)[labels]
    if not cand.any():
        return 0
    ny, nx = terrain.shape
    index = np.arange(ny * nx).reshape(ny, nx)
    source = ny * nx  # virtual node joined to every particle with a pinned, close-enough 4-neighbour
    rows: list[np.ndarray] = []
    cols: list[np.ndarray] = []
    pinned = ~movable
    for a, b in (((slice(None), slice(None, -1)), (slice(None), slice(1, None))),
                 ((slice(None, -1), slice(None)), (slice(1, None), slice(None)))):  # fmt: skip
        close = np.abs(terrain[a] - terrain[b]) < step
        both = close & cand[a] & cand[b]
        rows.append(index[a][both])
        cols.append(index[b][both])
        for c_side, p_side in ((a, b), (b, a)):
            seed = close & cand[c_side] & pinned[p_side]
            rows.append(index[c_side][seed])
            cols.append(np.full(int(seed.sum()), source))
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    graph = coo_matrix((np.ones(len(r), dtype=np.int8), (r, c)), shape=(source + 1, source + 1))
    _, comp = connected_components(graph, directed=False)
    reached = (comp[:source] == comp[source]).reshape(ny, nx) & cand
    heights[reached] = terrain[reached]
    movable[reached] = False
    return int(reached.sum())


def lowest_per_particle(
    pts: np.ndarray, finite: np.ndarray, origin: tuple[float, float], res: float, shape: tuple[int, int]
) -> np.ndarray:
    """(3, ny, nx) float64: z, x and y of the lowest of the points whose nearest particle each particle is
    (the raster's assignment: particle (row, col) sits at origin + (col, row) * res), NaN where no point
    is."""
    ny, nx = shape
    p = np.asarray(pts, dtype=np.float64)[finite]
    col = np.floor((p[:, 0] - origin[0]) / res + 0.5).astype(np.int64)
    row = np.floor((p[:, 1] - origin[1]) / res + 0.5).astype(np.int64)
    inside = (col >= 0) & (col < nx) & (row >= 0) & (row < ny)
    p, k = p[inside], row[inside] * nx + col[inside]
    out = np.full((3, ny * nx), np.nan)
    if len(k):
        order = np.lexsort((p[:, 2], k))  # by particle, lowest first
        first = order[np.r_[True, k[order][1:] != k[order][:-1]]]
        out[:, k[first]] = p[first][:, [2, 0, 1]].T
    return out.reshape(3, ny, nx)


#: Particles a chain may jump between two particles with points, over particles without any (the gaps
#: between a LiDAR's rings far away); 2 at 0.5 m spacing bridges a metre.
CHAIN_REACH = 2


def _chain_offsets(reach: int) -> list[tuple[int, int, list[tuple[int, int]]]]:
    """(di, dj, particles strictly between) for every neighbour offset up to ``reach`` in one half-plane."""
    out = []
    for di in range(0, reach + 1):
        for dj in range(-reach, reach + 1):
            if di == 0 and dj <= 0:
                continue
            if max(abs(di), abs(dj)) > reach:
                continue
            a_opts = {di // 2, -(-di // 2)}
            b_opts = {int(np.floor(dj / 2)), int(np.ceil(dj / 2))}
            between = sorted({(a, b) for a in a_opts for b in b_opts} - {(0, 0), (di, dj)})
            out.append((di, dj, between))
    return out


def _shifted(mask: np.ndarray, di: int, dj: int) -> np.ndarray:
    """``out[i, j] = mask[i + di, j + dj]`` (False outside)."""
    ny, nx = mask.shape
    out = np.zeros_like(mask)
    i0, i1 = max(0, -di), min(ny, ny - di)
    j0, j1 = max(0, -dj), min(nx, nx - dj)
    out[i0:i1, j0:j1] = mask[i0 + di : i1 + di, j0 + dj : j1 + dj]
    return out


def pin_continuous_ground(  # noqa: PLR0917
    heights: np.ndarray,
    movable: np.ndarray,
    lowest: np.ndarray,
    terrain: np.ndarray,
    max_slope_deg: float,
) -> int:
    """Raise, in place, each still-movable particle onto its lowest point (``lowest``: z, x, y from
    :func:`lowest_per_particle`) when a chain of particles with points joins it to a particle resting on the
    terrain, each link no steeper than ``max_slope_deg`` between the two lowest points (links join
    neighbours up to ``CHAIN_REACH`` particles apart when every particle between them has no point); a
    still-movable particle without points next to a raised one is raised onto ``terrain`` (the filled
    collision raster: its nearest point's height), at most to its highest raised neighbour, so the cloth
    between the rings of points follows them too. Returns how many particles were raised.

    A soft cloth stays below the terrain where the observed ground ends high up (the far edge of a ramp or a
    crest, the last rows of points before what the sensor cannot see): its particles there are held down by
    springs to lower, settled neighbours. Ground that continues the settled ground no steeper than the
    limit is terrain; a rock, a bush or a crown whose lowest visible points stand more steeply above the
    ground beside them breaks the chain and keeps the cloth under it. Only lowest points are used, so a cell
    where the ground shows beside an obstacle is pinned to that ground, never to the obstacle."""
    low, lx, ly = lowest
    has = np.isfinite(low)
    if not (movable & has).any():
        return 0
    ny, nx = low.shape
    index = np.arange(ny * nx).reshape(ny, nx)
    source = ny * nx
    tan = float(np.tan(np.radians(max_slope_deg)))
    rows: list[np.ndarray] = []
    cols: list[np.ndarray] = []
    for di, dj, between in _chain_offsets(CHAIN_REACH):
        link = has & _shifted(has, di, dj)
        for bi, bj in between:
            link &= ~_shifted(has, bi, bj)
        if not link.any():
            continue
        dz = _shifted_values(low, di, dj)[link] - low[link]
        run = np.hypot(_shifted_values(lx, di, dj)[link] - lx[link], _shifted_values(ly, di, dj)[link] - ly[link])
        link[link] = np.abs(dz) <= tan * run
        rows.append(index[link])
        cols.append(index[link] + di * nx + dj)
    settled = has & ~movable
    rows.append(index[settled])
    cols.append(np.full(int(settled.sum()), source))
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    graph = coo_matrix((np.ones(len(r), dtype=np.int8), (r, c)), shape=(source + 1, source + 1))
    _, comp = connected_components(graph, directed=False)
    reached = (comp[:source] == comp[source]).reshape(ny, nx) & movable & has
    raise_ = reached & (low > heights)
    heights[raise_] = low[raise_]
    movable[reached] = False
    if not raise_.any():
        return 0
    cap = np.full(heights.shape, -np.inf)
    raised = np.where(raise_, heights, -np.inf)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                cap = np.maximum(cap, _shifted_values(raised, di, dj, fill=-np.inf))
    gap = movable & ~has & np.isfinite(cap)
    lift = gap & (np.minimum(terrain, cap) > heights)
    heights[lift] = np.minimum(terrain, cap)[lift]
    movable[gap] = False
    return int(raise_.sum() + lift.sum())


def _shifted_values(values: np.ndarray, di: int, dj: int, fill: float = np.nan) -> np.ndarray:
    """``out[i, j] = values[i + di, j + dj]`` (``fill`` outside)."""
    ny, nx = values.shape
    out = np.full(values.shape, fill)
    i0, i1 = max(0, -di), min(ny, ny - di)
    j0, j1 = max(0, -dj), min(nx, nx - dj)
    out[i0:i1, j0:j1] = values[i0 + di : i1 + di, j0 + dj : j1 + dj]
    return out
