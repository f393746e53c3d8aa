"""Per-point passes compiled with numba (bounds, rasterisation, bilinear classification).

Each is one loop over the points in the reference's double arithmetic (``Rasterization.cpp``,
``c2cdist.cpp``), replacing a dozen numpy passes.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from stack.ground.neighbours import NEIGHBOUR_DX, NEIGHBOUR_DY


def _bounds(pts, finite):  # pragma: no cover - compiled
    """Marks finite rows of pts (N, >=3); returns (count, lo (3,), hi (3,)) over them."""
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    count = 0
    for i in range(pts.shape[0]):
        x = np.float64(pts[i, 0])
        y = np.float64(pts[i, 1])
        z = np.float64(pts[i, 2])
        ok = np.isfinite(x) and np.isfinite(y) and np.isfinite(z)
        finite[i] = ok
        if ok:
            count += 1
            lo[0] = min(lo[0], x)
            lo[1] = min(lo[1], y)
            lo[2] = min(lo[2], z)
            hi[0] = max(hi[0], x)
            hi[1] = max(hi[1], y)
            hi[2] = max(hi[2], z)
    return count, lo, hi


def _reciprocal(res):  # pragma: no cover - compiled
    """(exact, 1 / res): dividing by a power of two equals multiplying by its reciprocal, bit for bit."""
    mantissa, _ = math.frexp(res)
    return mantissa == 0.5, 1.0 / res


def _raster(pts, finite, ox, oy, res, nx, ny):  # noqa: PLR0917  # pragma: no cover - compiled
    """Nearest point's z per particle (NaN where none); the first point wins a tie."""
    raw = np.full(nx * ny, np.nan)
    best = np.full(nx * ny, np.inf)
    exact, inv = _reciprocal(res)
    # Both arithmetic branches are written out in this loop and in _cell_fractions': an inlined helper
    # choosing between them measured 1.7x (here) and 3x (there) slower.
    for i in range(pts.shape[0]):
        if not finite[i]:
            continue
        x = np.float64(pts[i, 0])
        y = np.float64(pts[i, 1])
        if exact:
            col = int((x - ox) * inv + 0.5)
            row = int((y - oy) * inv + 0.5)
        else:
            col = int((x - ox) / res + 0.5)
            row = int((y - oy) / res + 0.5)
        k = np.uint64(row * nx + col)  # unsigned: no negative-index wraparound code
        dx = x - (ox + col * res)
        dy = y - (oy + row * res)
        d = dx * dx + dy * dy
        if d < best[k]:
            best[k] = d
            raw[k] = np.float64(pts[i, 2])
    return raw.reshape(ny, nx)


CHUNK = 256  # points per block of the two-phase classification (its scratch stays in L1)


def _cell_fractions(pts, finite, start, m, ox, oy, res, cell, frac):  # noqa: PLR0917  # pragma: no cover
    """Lower-left particle (cell[q], cell[CHUNK + q]) and fractions (frac[q], frac[CHUNK + q]) of points
    start .. start + m; non-finite points get cell (0, 0). Gather-free, so the loop vectorises."""
    exact, inv = _reciprocal(res)
    s0 = np.uint64(start)  # unsigned: no negative-index wraparound code, which stops vectorisation
    if exact:
        for q in range(m):
            ok = finite[s0 + np.uint64(q)]
            dx = np.float64(pts[s0 + np.uint64(q), 0]) - ox if ok else 0.0
            dy = np.float64(pts[s0 + np.uint64(q), 1]) - oy if ok else 0.0
            col = int(dx * inv)
            row = int(dy * inv)
            frac[q] = (dx - col * res) * inv
            frac[CHUNK + q] = (dy - row * res) * inv
            cell[q] = col
            cell[CHUNK + q] = row
    else:
        for q in range(m):
            ok = finite[s0 + np.uint64(q)]
            dx = np.float64(pts[s0 + np.uint64(q), 0]) - ox if ok else 0.0
            dy = np.float64(pts[s0 + np.uint64(q), 1]) - oy if ok else 0.0
            col = int(dx / res)
            row = int(dy / res)
            frac[q] = (dx - col * res) / res
            frac[CHUNK + q] = (dy - row * res) / res
            cell[q] = col
            cell[CHUNK + q] = row


def _classify(pts, finite, heights, ox, oy, res, threshold, hac, ground):  # noqa: PLR0917  # pragma: no cover
    """Bilinear cloth height under each point; hac = z - cloth, ground = |hac| < threshold.

    Block by block: the cell arithmetic in a vectorised pass, then the four-corner gathers point by point
    (20 % faster than one scalar loop, same doubles).
    """
    nx = heights.shape[1]
    flat = heights.ravel()
    one = np.uint64(1)
    cell = np.empty(2 * CHUNK, dtype=np.int64)
    frac = np.empty(2 * CHUNK)
    n = pts.shape[0]
    for start in range(0, n, CHUNK):
        m = min(CHUNK, n - start)
        _cell_fractions(pts, finite, start, m, ox, oy, res, cell, frac)
        for q in range(m):
            i = np.uint64(start + q)
            if not finite[i]:
                hac[i] = np.nan
                ground[i] = False
                continue
            sx = frac[q]
            sy = frac[CHUNK + q]
            k = np.uint64(cell[CHUNK + q] * nx + cell[q])  # unsigned: no negative-index wraparound code
            up = k + np.uint64(nx)
            c = (
                flat[k] * (1 - sx) * (1 - sy)
                + flat[up] * (1 - sx) * sy
                + flat[up + one] * sx * sy
                + flat[k + one] * sx * (1 - sy)
            )
            rel = np.float64(pts[i, 2]) - c
            hac[i] = rel
            ground[i] = abs(rel) < threshold


_reciprocal = numba.njit(cache=True, nogil=True, inline="always")(_reciprocal)
_bounds = numba.njit(cache=True, nogil=True)(_bounds)
_raster = numba.njit(cache=True, nogil=True)(_raster)
_cell_fractions = numba.njit(cache=True, nogil=True)(_cell_fractions)
_classify = numba.njit(cache=True, nogil=True)(_classify)


def bounds(pts: np.ndarray) -> tuple[np.ndarray, int, np.ndarray, np.ndarray]:
    """(finite (N,) bool, finite count, lo (3,), hi (3,)) of ``pts`` (N, >=3)."""
    finite = np.empty(len(pts), dtype=np.bool_)
    count, lo, hi = _bounds(pts, finite)
    return finite, int(count), lo, hi


def raster(
    pts: np.ndarray, finite: np.ndarray, origin: tuple[float, float], res: float, shape: tuple[int, int]
):
    """Raw raster (ny, nx) float64 of the nearest point's z per particle, NaN where none."""
    return _raster(pts, finite, origin[0], origin[1], res, shape[1], shape[0])


def classify(  # noqa: PLR0917
    pts: np.ndarray,
    finite: np.ndarray,
    heights: np.ndarray,
    origin: tuple[float, float],
    res: float,
    threshold: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(height_above_cloth (N,) float32, ground (N,) bool); NaN / False for non-finite points."""
    hac = np.empty(len(pts), dtype=np.float32)
    ground = np.empty(len(pts), dtype=np.bool_)
    _classify(
        pts,
        finite,
        np.ascontiguousarray(heights, dtype=np.float64),
        origin[0],
        origin[1],
        res,
        threshold,
        hac,
        ground,
    )
    return hac, ground


def _neighbour_search(raw, out, cells, nx, ny, dx, dy):  # noqa: PLR0917  # pragma: no cover - compiled
    """The reference's breadth-first fill (``findHeightValByNeighbor``), its visited flags included."""
    n = nx * ny
    visited = np.zeros(n, dtype=np.bool_)
    queue = np.empty(n + 16 * len(cells) + 16, dtype=np.int64)
    back = np.empty(n + 16, dtype=np.int64)
    for c in cells:
        x0 = c % nx
        y0 = c // nx
        head = 0
        tail = 0
        nback = 0
        visited[c] = True  # the reference never clears the start particle's flag
        for k in range(16):
            xn = x0 + dx[k]
            yn = y0 + dy[k]
            if 0 <= xn < nx and 0 <= yn < ny:
                queue[tail] = yn * nx + xn
                tail += 1
        while head < tail:
            q = queue[head]
            head += 1
            back[nback] = q
            nback += 1
            if not np.isnan(raw[q]):
                out[c] = raw[q]
                for b in range(nback):
                    visited[back[b]] = False
                for b in range(head, tail):
                    visited[queue[b]] = False
                break
            qx = q % nx
            qy = q // nx
            for k in range(16):
                xn = qx + dx[k]
                yn = qy + dy[k]
                if 0 <= xn < nx and 0 <= yn < ny:
                    t = yn * nx + xn
                    if not visited[t]:
                        visited[t] = True
                        queue[tail] = t
                        tail += 1


_neighbour_search = numba.njit(cache=True, nogil=True)(_neighbour_search)


def _fill(raw, dx, dy):  # pragma: no cover - compiled
    """the authors' empty-particle fill in one pass: row towards +x, -x, column -y, +y, then BFS."""
    ny, nx = raw.shape
    flat = raw.ravel()
    out = flat.copy()
    down = np.full(nx, -1, dtype=np.int64)  # last valid row <= y per column
    up = np.full(ny * nx, -1, dtype=np.int64)  # first valid row >= y per cell (ny where none)
    for x in range(nx):
        nxt = ny
        for y in range(ny - 1, -1, -1):
            if not np.isnan(flat[y * nx + x]):
                nxt = y
            up[y * nx + x] = nxt
    isolated = np.empty(ny * nx, dtype=np.int64)
    n_iso = 0
    right = np.empty(nx, dtype=np.int64)
    for y in range(ny):
        row = y * nx
        nxt = nx
        for x in range(nx - 1, -1, -1):
            if not np.isnan(flat[row + x]):
                nxt = x
            right[x] = nxt
        last = -1
        for x in range(nx):
            k = row + x
            if not np.isnan(flat[k]):
                last = x
                down[x] = y
                continue
            if right[x] < nx:
                out[k] = flat[row + right[x]]
            elif last >= 0:
                out[k] = flat[row + last]
            elif down[x] >= 0:
                out[k] = flat[down[x] * nx + x]
            elif up[k] < ny:
                out[k] = flat[up[k] * nx + x]
            else:
                isolated[n_iso] = k
                n_iso += 1
    if n_iso:
        _neighbour_search(flat, out, isolated[:n_iso], nx, ny, dx, dy)
    return out.reshape(ny, nx)


_fill = numba.njit(cache=True, nogil=True)(_fill)


def fill(raw: np.ndarray) -> np.ndarray:
    """Compiled the authors' empty-particle fill for a float64 raster (NaN = no point)."""
    return _fill(np.ascontiguousarray(raw, dtype=np.float64), NEIGHBOUR_DX, NEIGHBOUR_DY)
