"""Rasterisation of the points onto the cloth particles, as the authors' ``Rasterization.cpp`` does it.

Each particle takes the height of the point nearest to it (in x, y) among the points whose rounded grid
position is that particle. A particle without a point takes, in this order, the first raw height found
scanning its row towards +x, then towards -x, then its column towards -y, then towards +y; when its row and
column are both empty, the first one reached by a breadth-first search over its 16 cloth neighbours.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from scipy import ndimage

# Neighbour offsets (dx, dy) in the order the reference's neighbour lists hold them.
NEIGHBOUR_OFFSETS: tuple[tuple[int, int], ...] = tuple(
    (dx * s, dy * s)
    for s in (1, 2)
    for dx, dy in ((-1, -1), (-1, 0), (-1, 1), (0, -1), (1, -1), (1, 0), (0, 1), (1, 1))
)
#: The same offsets as int64 arrays (dx, dy), for the compiled kernels.
NEIGHBOUR_DX = np.array([o[0] for o in NEIGHBOUR_OFFSETS], dtype=np.int64)
NEIGHBOUR_DY = np.array([o[1] for o in NEIGHBOUR_OFFSETS], dtype=np.int64)
_MAX_BFS_CELLS = 256


def nearest_point_heights(
    u: np.ndarray, v: np.ndarray, z: np.ndarray, shape: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """Raw raster: the nearest point's z per particle (NaN where none) and each point's flat cell index.

    ``u``, ``v``: (N,) point positions in cells from the grid origin (>= 0); ``z``: (N,) heights.
    Returns ``(heights (ny, nx) of z's dtype, cell (N,) intp)``.
    """
    ny, nx = shape
    col = (u + 0.5).astype(np.intp)
    row = (v + 0.5).astype(np.intp)
    cell = row * nx + col
    du = u - col
    dv = v - row
    dist = du * du + dv * dv
    best = np.full(ny * nx, np.inf, dtype=dist.dtype)
    np.minimum.at(best, cell, dist)
    winners = np.flatnonzero(dist == best[cell])[::-1]  # reversed: on an exact tie the first point wins
    raw = np.full(ny * nx, np.nan, dtype=z.dtype)
    raw[cell[winners]] = z[winners]
    return raw.reshape(shape), cell


def fill_empty(raw: np.ndarray) -> np.ndarray:
    """Heights for every particle: ``raw`` where set, else the reference's scanline / BFS fill."""
    ny, nx = raw.shape
    valid = ~np.isnan(raw)
    out = raw.copy()
    empty = ~valid
    if not empty.any() or not valid.any():
        return out
    cols = np.arange(nx)
    rows = np.arange(ny)[:, None]
    right = np.minimum.accumulate(np.where(valid, cols, nx)[:, ::-1], axis=1)[:, ::-1]
    left = np.maximum.accumulate(np.where(valid, cols, -1), axis=1)
    down = np.maximum.accumulate(np.where(valid, rows, -1), axis=0)
    up = np.minimum.accumulate(np.where(valid, rows, ny)[::-1], axis=0)[::-1]
    rr, cc = np.nonzero(empty)
    src_r = rr.copy()
    src_c = right[rr, cc]
    todo = src_c >= nx
    src_c[todo] = left[rr[todo], cc[todo]]
    todo &= src_c < 0
    src_c[todo] = cc[todo]
    src_r[todo] = down[rr[todo], cc[todo]]
    todo2 = todo & (src_r < 0)
    src_r[todo2] = up[rr[todo2], cc[todo2]]
    todo2 &= src_r >= ny
    ok = ~todo2
    out[rr[ok], cc[ok]] = raw[src_r[ok], src_c[ok]]
    if todo2.any():
        _fill_isolated(raw, out, rr[todo2], cc[todo2])
    return out


def _fill_isolated(raw: np.ndarray, out: np.ndarray, rr: np.ndarray, cc: np.ndarray) -> None:
    """Particles whose row and column hold no point: breadth-first search over the cloth neighbours."""
    from stack.ground import pointops

    if pointops.AVAILABLE:
        pointops.neighbour_search(raw, out, rr, cc)
        return
    if len(rr) > _MAX_BFS_CELLS:
        # Many isolated particles (a very sparse cloud): the nearest raw cell stands in for the search.
        idx = ndimage.distance_transform_cdt(np.isnan(raw), metric="chessboard", return_indices=True)[1]
        out[rr, cc] = raw[idx[0][rr, cc], idx[1][rr, cc]]
        return
    ny, nx = raw.shape
    for r0, c0 in zip(rr.tolist(), cc.tolist(), strict=True):
        seen = {(r0, c0)}
        queue = deque()
        for dx, dy in NEIGHBOUR_OFFSETS:
            r, c = r0 + dy, c0 + dx
            if 0 <= r < ny and 0 <= c < nx:
                queue.append((r, c))
        while queue:
            r, c = queue.popleft()
            if not np.isnan(raw[r, c]):
                out[r0, c0] = raw[r, c]
                break
            for dx, dy in NEIGHBOUR_OFFSETS:
                rn, cn = r + dy, c + dx
                if 0 <= rn < ny and 0 <= cn < nx and (rn, cn) not in seen:
                    seen.add((rn, cn))
                    queue.append((rn, cn))
