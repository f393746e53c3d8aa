"""The cloth's spring relaxation in the authors' particle order, compiled with numba: the same cloth.

The reference relaxes the springs particle by particle in row-major order, each particle meeting its 16
neighbours in the order its neighbour list was built (``Cloth.cpp``); the result depends strongly on that
order (run backwards it labels 14 % of a KITTI scan differently), so both kernels keep it exactly, in
float64, single-threaded, hence deterministic. Heights are in original z: the cloth rises onto the terrain.
The default kernel is :mod:`stack.ground.skewed` (a wavefront's particles four to a SIMD instruction,
about 2 x faster); the scalar row-major kernel here takes clouds whose skewed arrays would pass
``SKEWED_MAX_BYTES``. It goes front by front too, one particle at a time, and skips particles whose whole
neighbourhood is pinned.
"""

from __future__ import annotations

from typing import Literal

import numba
import numpy as np

from stack.ground import skewed
from stack.ground.neighbours import NEIGHBOUR_DX, NEIGHBOUR_DY
from stack.ground.skewed import SKEW, _front

SKEWED_MAX_BYTES = 256 * 2**20  # above this the row-major kernel runs: square grids need ~6 x 24 B a particle
Layout = Literal["auto", "skewed", "row-major"]
PAD = 2  # absent particles around the cloth, so neighbour look-ups need no bounds checks
ABSENT, PINNED, MOVABLE = 0, 1, 2


def _refresh_active(state, active, offsets, stride, nx, ny):  # noqa: PLR0917  # pragma: no cover
    """active[i]: particle i or one of its 16 neighbours is movable (state 2)."""
    for y in range(ny):
        for x in range(nx):
            i = (y + PAD) * stride + x + PAD
            a = state[i] == MOVABLE
            if not a:
                for k in range(16):
                    if state[i + offsets[k]] == MOVABLE:
                        a = True
                        break
            active[i] = a


def _is_active(state, i, offsets):  # pragma: no cover - compiled
    """Particle i or one of its 16 neighbours is movable (state 2)."""
    if state[i] == MOVABLE:
        return True
    for k in range(16):
        if state[i + offsets[k]] == MOVABLE:
            return True
    return False


def _run(h, old, state, terrain, shape, params, max_iterations, offsets):  # noqa: PLR0917  # pragma: no cover
    """Iterate in place on the padded grid; returns the iterations run.

    ``state``: 0 outside the cloth, 1 pinned, 2 movable; params = (double, single, disp, keep, stop).
    The factor tables make the reference's three cases branch-free: a pinned or absent end moves by 0.
    """
    ny, nx = shape[0], shape[1]
    stride = nx + 2 * PAD
    double, single, disp, keep, stop = params[0], params[1], params[2], params[3], params[4]
    # own[si * 3 + sj]: fraction of the gap particle i moves towards j; other[...]: j towards i.
    own = np.zeros(9)
    other = np.zeros(9)
    own[MOVABLE * 3 + MOVABLE] = double
    other[MOVABLE * 3 + MOVABLE] = double
    own[MOVABLE * 3 + PINNED] = single
    other[PINNED * 3 + MOVABLE] = single
    active = np.zeros(h.size, dtype=np.bool_)
    for y in range(ny):
        for x in range(nx):
            i = (y + PAD) * stride + x + PAD
            if h[i] > terrain[i]:
                h[i] = terrain[i]
                state[i] = PINNED
    _refresh_active(state, active, offsets, stride, nx, ny)
    pinned = np.empty(h.size, dtype=np.int64)
    it = 0
    while it < max_iterations:
        it += 1
        for i in range(h.size):
            if state[i] == MOVABLE:
                t = h[i]
                h[i] = h[i] + (h[i] - old[i]) * keep + disp
                old[i] = t
        # Wavefronts x + 5 y = t: particles of one front are 5 apart (disjoint neighbourhoods) and every
        # overlapping pair keeps its row-major order, so this is the serial sweep, bit for bit, with
        # independent particles back to back for the CPU to overlap.
        for t in range(nx + SKEW * (ny - 1)):
            y_first, y_last = _front(t, nx, ny)
            for y in range(y_first, y_last + 1):
                # Unsigned indices: numba then emits no negative-index wraparound code (a 30 % faster sweep).
                i = np.uint64((y + PAD) * stride + PAD + t - SKEW * y)
                if not active[i]:
                    continue
                si = state[i] * 3
                hi = h[i]
                for k in range(16):
                    j = np.uint64(np.int64(i) + offsets[k])
                    code = np.uint64(si + state[j])
                    gap = h[j] - hi
                    hi += gap * own[code]
                    h[j] -= gap * other[code]
                h[i] = hi
        max_diff = 0.0
        n_pin = 0
        for i in range(h.size):
            if state[i] == MOVABLE:
                max_diff = max(max_diff, abs(old[i] - h[i]))
                if h[i] > terrain[i]:
                    h[i] += terrain[i] - h[i]  # the reference's offsetPos, rounding included
                    state[i] = PINNED
                    pinned[n_pin] = i
                    n_pin += 1
        # Only a newly pinned particle and its neighbours (symmetric offsets) can have lost activity.
        for p in range(n_pin):
            i = pinned[p]
            if active[i]:
                active[i] = _is_active(state, i, offsets)
            for k in range(16):
                j = i + offsets[k]
                if active[j]:
                    active[j] = _is_active(state, j, offsets)
        if max_diff != 0.0 and max_diff < stop:
            break
    return it


_is_active = numba.njit(cache=True, nogil=True, inline="always")(_is_active)
_refresh_active = numba.njit(cache=True, nogil=True)(_refresh_active)
_run = numba.njit(cache=True, nogil=True)(_run)


def relax_cloth(
    terrain: np.ndarray,
    start: np.ndarray,
    previous: np.ndarray,
    *,
    double: float,
    single: float,
    disp: float,
    keep: float,
    stop: float,
    max_iterations: int,
    layout: Layout = "auto",
) -> tuple[np.ndarray, np.ndarray, int]:
    """Run the cloth on ``terrain`` ((ny, nx) float64 particle heights, original z) from ``start``.

    ``previous`` holds the heights one iteration earlier (Verlet velocity); a particle that passes its terrain
    height is set to it and pinned. Returns (heights (ny, nx) float64, movable (ny, nx) bool, iterations run).

    ``layout``: "skewed" (vectorised fronts), "row-major" (this module's kernel) or "auto" (skewed unless
    its arrays would exceed ``SKEWED_MAX_BYTES``); all give the same cloth, bit for bit.
    """
    if layout not in {"auto", "skewed", "row-major"}:
        raise ValueError(f"layout must be 'auto', 'skewed' or 'row-major', got {layout!r}")
    params = np.array([double, single, disp, keep, stop], dtype=np.float64)
    if layout == "skewed" or (layout == "auto" and skewed.skewed_bytes(terrain.shape) <= SKEWED_MAX_BYTES):
        return skewed.simulate_skewed(terrain, start, previous, params, max_iterations)
    ny, nx = terrain.shape
    padded = (ny + 2 * PAD, nx + 2 * PAD)
    inner = (slice(PAD, PAD + ny), slice(PAD, PAD + nx))
    h = np.zeros(padded)
    h[inner] = start
    old = np.zeros(padded)
    old[inner] = previous
    state = np.zeros(padded, dtype=np.int8)
    state[inner] = MOVABLE
    hv = np.full(padded, np.inf)
    hv[inner] = terrain
    offsets = NEIGHBOUR_DY * padded[1] + NEIGHBOUR_DX
    shape = np.array([ny, nx], dtype=np.int64)
    it = _run(h.ravel(), old.ravel(), state.ravel(), hv.ravel(), shape, params, max_iterations, offsets)
    return h[inner].copy(), state[inner] == MOVABLE, int(it)
