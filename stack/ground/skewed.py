"""The serial spring sweep on a wavefront-skewed grid, four particles of a front per vector instruction.

The reference relaxes particle by particle in row-major order. Particles on one wavefront x + 5 y = t have
disjoint neighbourhoods (16 neighbours reach 2 particles), and every overlapping pair keeps its row-major
order when the fronts are taken in turn, so relaxing a whole front at once is the serial sweep to the bit.
Here the grid is stored skewed, particle (x, y) at ``(x + 5 y + TPAD) * lanes + y + PAD``: a front's
particles are contiguous and each of the 16 neighbours is at one constant offset for the whole front, so
``_relax_block`` does four particles with one vector load, multiply and store per step, in the same
double operations, the same order, as the scalar loop (no fast-math, no fused multiply-add).

The per-particle factor tables are folded into two arrays: ``mv`` (1 movable, 0 pinned or absent) and
``fa`` (``double`` movable, ``single`` pinned, 0 absent). A particle moves by ``mv[i] * fa[j]`` of the gap
to j, and j by ``mv[j] * fa[i]``: exactly the reference's 0, single or double, products by 0 and 1 being
exact. Absent particles (padding, and the lanes a last block runs past the front) have both at 0 and move
nothing. The skewed arrays cost about 6 x the particle count for a square grid; :mod:`stack.ground.sweep`
falls back to the row-major kernel when they would not fit its memory budget.
"""

from __future__ import annotations

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from stack.ground.neighbours import NEIGHBOUR_DX, NEIGHBOUR_DY, NEIGHBOUR_OFFSETS

SKEW = 5  # front slope: neighbourhoods reach 2 particles, so a front needs 5 columns between rows
PAD = 2  # absent lanes below the first row and above the last (neighbour rows y - 2 .. y + 2)
TPAD = 2 + SKEW * 2  # absent fronts on each side: a neighbour is at most dx + 5 dy = 12 fronts away
LANES = 4  # particles per block: one 256-bit vector of doubles
BYTES_PER_CELL = 3 * 8  # skewed h, mv and fa (float64)
BYTES_PER_PARTICLE = 2 * 8  # compact old and terrain (float64)


def skewed_bytes(shape: tuple[int, int]) -> int:
    """Memory of the skewed solver's arrays for a (ny, nx) cloth, bytes."""
    ny, nx = shape
    return _cells(nx, ny) * BYTES_PER_CELL + nx * ny * BYTES_PER_PARTICLE


def _lanes(ny: int) -> int:
    """Lanes of a front: the rows, their padding and a last block's overrun."""
    return ny + 2 * PAD + LANES


def _cells(nx: int, ny: int) -> int:
    """Cells of the skewed arrays: (fronts + padding) x lanes."""
    return (nx + SKEW * (ny - 1) + 2 * TPAD) * _lanes(ny)


@intrinsic
def _relax_block(typingctx, h, mv, fa, i, offsets):  # noqa: PLR0917
    """Relax particles i .. i + 3 against their 16 neighbours (``offsets``), as four scalar loops would.

    For each neighbour j in order: gap = h[j] - h[i]; h[i] += gap * (mv[i] * fa[j]);
    h[j] -= gap * (mv[j] * fa[i]); h[i] stays in a register over the 16 steps, as in the reference.
    """
    float_arrays = all(
        isinstance(a, types.Array) and a.dtype == types.float64 and a.ndim == 1 and a.layout == "C"
        for a in (h, mv, fa)
    )
    if not (float_arrays and isinstance(i, types.Integer) and isinstance(offsets, types.Array)):
        return None
    if offsets.dtype != types.int64 or offsets.layout != "C":
        return None

    def codegen(context, builder, signature, args):
        hv, mvv, fav, iv, offv = args
        hp, mp, fp = (
            context.make_array(ty)(context, builder, value).data
            for ty, value in zip(signature.args[:3], (hv, mvv, fav), strict=True)
        )
        op = context.make_array(signature.args[4])(context, builder, offv).data
        vec = ir.VectorType(ir.DoubleType(), LANES)

        def at(ptr, index):
            return builder.bitcast(cgutils.gep(builder, ptr, index), vec.as_pointer())

        def load(ptr, index):
            return builder.load(at(ptr, index), align=8)

        hi, mi, fi = load(hp, iv), load(mp, iv), load(fp, iv)
        for k in range(len(NEIGHBOUR_OFFSETS)):
            j = builder.add(iv, builder.load(cgutils.gep(builder, op, k)))
            hj, mj, fj = load(hp, j), load(mp, j), load(fp, j)
            gap = builder.fsub(hj, hi)
            hi = builder.fadd(hi, builder.fmul(gap, builder.fmul(mi, fj)))
            builder.store(builder.fsub(hj, builder.fmul(gap, builder.fmul(mj, fi))), at(hp, j), align=8)
        builder.store(hi, at(hp, iv), align=8)
        return context.get_dummy_value()

    return types.void(h, mv, fa, i, offsets), codegen


def _front(t, nx, ny):  # pragma: no cover - compiled
    """Rows (first, last) of the particles on front t."""
    return max(0, (t - nx + SKEW) // SKEW), min(ny - 1, t // SKEW)


def _run(start, previous, terrain, params, max_iterations):  # pragma: no cover - compiled
    """Skew the (ny, nx) grids, iterate, unskew; returns (heights, movable, iterations run).

    params = (double, single, disp, keep, stop). ``old`` and ``hv`` (terrain) are compact, front by front.
    """
    ny, nx = terrain.shape
    double, single, disp, keep, stop = params[0], params[1], params[2], params[3], params[4]
    lanes = _lanes(ny)
    fronts = nx + SKEW * (ny - 1)
    offsets = (NEIGHBOUR_DX + SKEW * NEIGHBOUR_DY) * lanes + NEIGHBOUR_DY
    h = np.zeros(_cells(nx, ny))
    mv = np.zeros_like(h)
    fa = np.zeros_like(h)
    old = np.empty(nx * ny)
    hv = np.empty(nx * ny)
    c = 0
    for t in range(fronts):
        y0, y1 = _front(t, nx, ny)
        base = np.uint64((t + TPAD) * lanes + PAD)
        for y in range(y0, y1 + 1):
            i = base + np.uint64(y)
            x = t - SKEW * y
            h[i] = start[y, x]
            old[c] = previous[y, x]
            hv[c] = terrain[y, x]
            mv[i] = 1.0
            fa[i] = double
            if h[i] > hv[c]:
                h[i] = hv[c]
                mv[i] = 0.0
                fa[i] = single
            c += 1
    it = 0
    while it < max_iterations:
        it += 1
        # One pass per iteration: gravity runs TPAD fronts ahead of the springs (so every particle a front
        # reaches has had it) and the collision check TPAD fronts behind (no later front reaches back).
        max_diff = 0.0
        cg = 0
        cp = 0
        for step in range(fronts + 2 * TPAD):
            if step < fronts:
                y0, y1 = _front(step, nx, ny)
                base = np.uint64((step + TPAD) * lanes + PAD)
                for y in range(y0, y1 + 1):
                    i = base + np.uint64(y)
                    if mv[i] != 0.0:
                        before = h[i]
                        h[i] = h[i] + (h[i] - old[cg]) * keep + disp
                        old[cg] = before
                    cg += 1
            t = step - TPAD
            if 0 <= t < fronts:
                y0, y1 = _front(t, nx, ny)
                base = np.uint64((t + TPAD) * lanes + PAD)
                for y in range(y0, y1 + 1, LANES):
                    _relax_block(h, mv, fa, base + np.uint64(y), offsets)
            t = step - 2 * TPAD
            if t >= 0:
                y0, y1 = _front(t, nx, ny)
                base = np.uint64((t + TPAD) * lanes + PAD)
                for y in range(y0, y1 + 1):
                    i = base + np.uint64(y)
                    if mv[i] != 0.0:
                        max_diff = max(max_diff, abs(old[cp] - h[i]))
                        if h[i] > hv[cp]:
                            h[i] += hv[cp] - h[i]  # the reference's offsetPos, rounding included
                            mv[i] = 0.0
                            fa[i] = single
                    cp += 1
        if max_diff != 0.0 and max_diff < stop:
            break
    heights = np.empty((ny, nx))
    movable = np.empty((ny, nx), dtype=np.bool_)
    for y in range(ny):
        for x in range(nx):
            i = (x + SKEW * y + TPAD) * lanes + y + PAD
            heights[y, x] = h[i]
            movable[y, x] = mv[i] != 0.0
    return heights, movable, it


_front = numba.njit(cache=True, nogil=True, inline="always")(_front)
_lanes = numba.njit(cache=True, nogil=True, inline="always")(_lanes)
_cells = numba.njit(cache=True, nogil=True, inline="always")(_cells)
_run = numba.njit(cache=True, nogil=True)(_run)


def simulate_skewed(
    terrain: np.ndarray,
    start: np.ndarray,
    previous: np.ndarray,
    params: np.ndarray,
    max_iterations: int,
) -> tuple[np.ndarray, np.ndarray, int]:
    """The serial sweep on (ny, nx) float64 grids; params = (double, single, disp, keep, stop).

    Returns (heights (ny, nx), movable (ny, nx) bool, iterations run), bit for bit the row-major sweep's.
    """
    grids = (np.ascontiguousarray(g, dtype=np.float64) for g in (start, previous, terrain))
    heights, movable, it = _run(*grids, np.asarray(params, dtype=np.float64), max_iterations)
    return heights, movable, int(it)
