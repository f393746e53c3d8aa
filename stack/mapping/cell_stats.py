"""Per-cell point statistics of one scan for the elevation map, in one compiled pass over the points."""

from __future__ import annotations

import numba
import numpy as np


def _cell_stats(xy, h, g, res, kx0, ky0, r0, c0, n, max_h, counts, hmax, gsum):  # noqa: PLR0917  # pragma: no cover
    """Adds each kept point to its storage cell: ``counts`` += 1, ``hmax`` = max(h), ``gsum`` += g (in
    double, in point order). A point is kept when finite, inside the window and ``h <= max_h``.
    Returns the number kept."""
    kept = 0
    for p in range(xy.shape[0]):
        hp = h[p]
        gp = g[p]
        if not (np.isfinite(hp) and np.isfinite(gp) and hp <= max_h):
            continue
        j = np.floor(np.float64(xy[p, 0]) / res) - kx0  # float: NaN / inf fail the bounds
        i = np.floor(np.float64(xy[p, 1]) / res) - ky0
        if not (j >= 0 and j < n and i >= 0 and i < n):
            continue
        row = np.int64(i) + r0
        col = np.int64(j) + c0
        if row >= n:
            row -= n
        if col >= n:
            col -= n
        flat = row * n + col
        counts[flat] += 1
        if not (hmax[flat] >= hp):  # numpy's maximum: keeps the stored value on a tie
            hmax[flat] = hp
        gsum[flat] += np.float64(gp)
        kept += 1
    return kept


_cell_stats = numba.njit(cache=True, nogil=True)(_cell_stats)


def cell_stats(
    xy: np.ndarray,
    height: np.ndarray,
    ground: np.ndarray,
    *,
    resolution: float,
    window_index: tuple[int, int],
    start_index: tuple[int, int],
    n: int,
    max_height: float | None,
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """(kept points, counts (n*n,) int64, highest ``height`` (n*n,) float32 (-inf: none), sum of
    ``ground`` (n*n,) float64) per flat storage cell of a circular ``n`` x ``n`` window.

    ``xy`` (N, 2) metres; ``height``, ``ground`` (N,) float32; ``window_index`` (kx0, ky0): the absolute
    lattice index of unrolled cell (0, 0), ``start_index`` (row, col) its storage cell. Points with a
    non-finite height or ground, outside the window or higher than ``max_height`` (compared in float32)
    are left out."""
    counts = np.zeros(n * n, np.int64)
    hmax = np.full(n * n, -np.inf, dtype=np.float32)
    gsum = np.zeros(n * n, np.float64)
    bound = np.float32(np.inf if max_height is None else max_height)
    kx0, ky0 = window_index
    r0, c0 = start_index
    kept = _cell_stats(
        xy, height, ground, float(resolution), kx0, ky0, r0, c0, n, bound, counts, hmax, gsum
    )
    return kept, counts, hmax, gsum
