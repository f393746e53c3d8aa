"""Reference rasterisation in numpy, for the compiled :mod:`stack.ground.pointops` passes.

Each particle takes the height of the point nearest to it (in x, y) among the points whose rounded grid
position is that particle. A particle without a point takes, in this order, the first raw height found
scanning its row towards +x, then towards -x, then its column towards -y, then towards +y; when its row and
column are both empty, the first one reached by a breadth-first search over its 16 cloth neighbours.
"""

from __future__ import annotations

import numpy as np

from stack.ground import pointops
from stack.ground.neighbours import NEIGHBOUR_DX, NEIGHBOUR_DY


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
    """Particles whose row and column hold no point: the compiled breadth-first search over the cloth
    neighbours (what this reference checks is the scanline part)."""
    ny, nx = raw.shape
    flat_out = out.reshape(-1)
    cells = np.sort(rr.astype(np.int64) * nx + cc)
    filled = flat_out.astype(np.float64)
    pointops._neighbour_search(  # noqa: SLF001
        raw.reshape(-1).astype(np.float64), filled, cells, nx, ny, NEIGHBOUR_DX, NEIGHBOUR_DY
    )
    flat_out[cells] = filled[cells]
