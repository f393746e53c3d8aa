"""The camera's coarse-to-fine bookkeeping around Embree (see ``stack.sim.camera``), compiled with numba.

``spread`` turns the traced even-even samples into a full triangle image (a pixel between samples that all
hit the same triangle takes it, others are marked unknown and traced); ``fill`` gives the pixels that were
not traced their distance to their triangle's plane. Both do the numpy version's float32 operations in the
same order (bit-identical frames, tests/stack/sim/test_coarse.py); the numpy path is the tests' reference.
"""

from __future__ import annotations

import numba
import numpy as np

UNKNOWN = -2


def _spread_loop(  # noqa: PLR0917 - a compiled kernel takes arrays positionally
    tc: np.ndarray, dc: np.ndarray, h: int, w: int, tri: np.ndarray, dist: np.ndarray
) -> int:
    hc, wc = tc.shape
    inf = np.float32(np.inf)
    n_unknown = 0
    for v in range(h):
        i = v >> 1
        for u in range(w):
            j = u >> 1
            k = v * w + u
            t = UNKNOWN
            d = inf
            if (v & 1) == 0 and (u & 1) == 0:
                t = tc[i, j]
                d = dc[i, j]
            elif (v & 1) == 0:
                if j < wc - 1 and tc[i, j] == tc[i, j + 1]:
                    t = tc[i, j]
            elif (u & 1) == 0:
                if i < hc - 1 and tc[i, j] == tc[i + 1, j]:
                    t = tc[i, j]
            elif i < hc - 1 and j < wc - 1:
                a = tc[i, j]
                if a == tc[i, j + 1] and tc[i + 1, j] == tc[i + 1, j + 1] and a == tc[i + 1, j]:
                    t = a
            tri[k] = t
            dist[k] = d
            if t == UNKNOWN:
                n_unknown += 1
    return n_unknown


def _fill_loop(  # noqa: PLR0917 - a compiled kernel takes arrays positionally
    dist: np.ndarray,
    tri: np.ndarray,
    traced: np.ndarray,
    ws: np.ndarray,
    num: np.ndarray,
    nx: np.ndarray,
    ny: np.ndarray,
    nz: np.ndarray,
) -> None:
    for k in range(dist.shape[0]):
        t = tri[k]
        if traced[k] or t < 0:
            continue
        den = nx[t] * ws[0, k]
        den += ny[t] * ws[1, k]
        den += nz[t] * ws[2, k]
        dist[k] = num[t] / den


_spread_loop = numba.njit(cache=True, nogil=True)(_spread_loop)
_fill_loop = numba.njit(cache=True, nogil=True)(_fill_loop)


def _spread_numpy(tc: np.ndarray, dc: np.ndarray, h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    unknown = np.int32(UNKNOWN)
    tri = np.full((h, w), unknown, dtype=np.int32)
    tri[0::2, 0::2] = tc
    hc, wc = tc.shape
    same_h = tc[:, :-1] == tc[:, 1:]
    same_v = tc[:-1, :] == tc[1:, :]
    tri[0::2, 1::2][:, : wc - 1] = np.where(same_h, tc[:, :-1], unknown)
    tri[1::2, 0::2][: hc - 1, :] = np.where(same_v, tc[:-1, :], unknown)
    same_d = same_h[:-1] & same_h[1:] & same_v[:, :-1]
    tri[1::2, 1::2][: hc - 1, : wc - 1] = np.where(same_d, tc[:-1, :-1], unknown)
    dist = np.full((h, w), np.inf, dtype=np.float32)
    dist[0::2, 0::2] = dc
    return tri.ravel(), dist.ravel()


def spread(
    tri_coarse: np.ndarray, dist_coarse: np.ndarray, height: int, width: int, *, compiled: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Triangle (H*W,) int32 (``UNKNOWN`` = to trace) and distance (H*W,) float32 (inf off the samples) images
    from the samples of the even rows and columns: ``tri_coarse``/``dist_coarse`` ((H+1)//2, (W+1)//2)."""
    tc = np.ascontiguousarray(tri_coarse, dtype=np.int32)
    dc = np.ascontiguousarray(dist_coarse, dtype=np.float32)
    if not compiled:
        return _spread_numpy(tc, dc, height, width)
    tri = np.empty(height * width, dtype=np.int32)
    dist = np.empty(height * width, dtype=np.float32)
    _spread_loop(tc, dc, height, width, tri, dist)
    return tri, dist


def fill(
    dist: np.ndarray,
    tri: np.ndarray,
    traced: np.ndarray,
    origin: np.ndarray,
    ws: np.ndarray,
    *,
    planes: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    compiled: bool = True,
) -> None:
    """Set ``dist`` (N,) float32 in place, for the pixels neither ``traced`` (N,) bool nor off every triangle
    (``tri`` (N,) < 0), to the distance along ``ws`` (3, N) from ``origin`` (3,) to the plane of their
    triangle (``planes``: the scene's float32 nx, ny, nz, c per triangle)."""
    nx, ny, nz, c = planes
    o = np.asarray(origin, dtype=np.float32)
    num = c - (nx * o[0] + ny * o[1] + nz * o[2])  # per triangle first: T << N
    if not compiled:
        idx = np.flatnonzero(~traced & (tri >= 0))
        if len(idx):
            t = np.take(tri, idx)
            d = np.take(ws, idx, axis=1)
            den = np.take(nx, t) * d[0]
            den += np.take(ny, t) * d[1]
            den += np.take(nz, t) * d[2]
            with np.errstate(divide="ignore", invalid="ignore"):
                dist[idx] = np.take(num, t) / den
        return
    _fill_loop(dist, tri, traced, np.ascontiguousarray(ws, dtype=np.float32), num, nx, ny, nz)
