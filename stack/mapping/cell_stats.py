"""Per-point passes of the elevation map update, compiled with numba: the window crop and the per-cell
statistics of one scan."""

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


def _in_window(points, x0, x1, y0, y1, keep):  # noqa: PLR0917  # pragma: no cover - compiled
    """keep[i] = x0 <= x < x1 and y0 <= y < y1 and z finite (in the points' precision); returns the count."""
    n = 0
    for i in range(points.shape[0]):
        x, y = points[i, 0], points[i, 1]
        ok = x >= x0 and x < x1 and y >= y0 and y < y1 and np.isfinite(points[i, 2])
        keep[i] = ok
        n += ok
    return n


_cell_stats = numba.njit(cache=True, nogil=True)(_cell_stats)
_in_window = numba.njit(cache=True, nogil=True)(_in_window)


def crop_to_window(points: np.ndarray, origin: tuple[float, float], length: float) -> np.ndarray:
    """The rows of ``points`` (N, 3) float32 or float64 inside the square window ``[origin, origin +
    length)`` (metres; bounds compared in the points' precision, as numpy compares an array with a Python
    float) with a finite z; NaN / inf x, y fail the bounds test. ``points`` itself when every row is in."""
    cast = points.dtype.type
    ox, oy = origin
    keep = np.empty(len(points), np.bool_)
    n = _in_window(points, cast(ox), cast(ox + length), cast(oy), cast(oy + length), keep)
    return points if n == len(points) else np.compress(keep, points, axis=0)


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
