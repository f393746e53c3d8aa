"""The compiled serial spring kernel against a plain row-major sweep written from the authors' loop order."""

from __future__ import annotations

import numpy as np
import pytest

from stack.ground.config import DOUBLE_MOVE, SINGLE_MOVE
from stack.ground.raster import NEIGHBOUR_OFFSETS
from stack.ground.serial import AVAILABLE, simulate_serial

pytestmark = pytest.mark.skipif(not AVAILABLE, reason="the serial kernel needs numba")


def sweep(terrain, start, previous, *, double, single, disp, keep, stop, max_iterations):  # noqa: PLR0913
    """One particle at a time in row-major order, each meeting its 16 neighbours in NEIGHBOUR_OFFSETS
    order: both movable -> each moves ``double`` of the gap, one pinned -> the movable one ``single``."""
    ny, nx = terrain.shape
    h, old = start.astype(np.float64).copy(), previous.astype(np.float64).copy()
    movable = np.ones((ny, nx), dtype=bool)
    over = h > terrain
    h[over], movable[over] = terrain[over], False
    it = 0
    while it < max_iterations:
        it += 1
        t = h.copy()
        h[movable] = h[movable] + (h[movable] - old[movable]) * keep + disp
        old[movable] = t[movable]
        for y in range(ny):
            for x in range(nx):
                hi = h[y, x]
                for dx, dy in NEIGHBOUR_OFFSETS:
                    u, v = x + dx, y + dy
                    if not (0 <= u < nx and 0 <= v < ny):
                        continue
                    a, b = movable[y, x], movable[v, u]
                    own = double if a and b else single if a else 0.0
                    other = double if a and b else single if b else 0.0
                    gap = h[v, u] - hi
                    hi += gap * own
                    h[v, u] -= gap * other
                h[y, x] = hi
        max_diff = float(np.max(np.abs(old - h)[movable], initial=0.0))
        over = movable & (h > terrain)
        h[over] += terrain[over] - h[over]
        movable &= ~over
        if max_diff != 0.0 and max_diff < stop:
            break
    return h, movable, it


@pytest.mark.parametrize("shape", [(1, 1), (3, 17), (9, 4), (14, 23), (26, 11)])
@pytest.mark.parametrize("rigidness", [1, 3])
def test_kernel_is_bitwise_the_row_major_sweep(shape: tuple[int, int], rigidness: int) -> None:
    """The kernel's wavefront order (fronts x + 5 y = t, each front's particles back to back) changes
    nothing, to the bit."""
    rng = np.random.default_rng(shape[0] * 100 + shape[1] + rigidness)
    ny, nx = shape
    x, y = np.meshgrid(np.linspace(0.0, 5.0, nx), np.linspace(0.0, 5.0, ny))
    terrain = 0.8 * np.sin(1.3 * x) * np.cos(0.9 * y) + rng.normal(0.0, 0.05, shape)
    terrain[rng.random(shape) < 0.08] += 1.5  # spikes that pin particles early
    start = np.full(shape, terrain.min() - 0.05)
    kw = dict(double=DOUBLE_MOVE[rigidness], single=SINGLE_MOVE[rigidness], disp=0.02, keep=0.99, stop=0.005)
    for budget in (1, 7, 60):
        want = sweep(terrain, start, start, max_iterations=budget, **kw)
        got = simulate_serial(terrain, start, start, max_iterations=budget, **kw)
        assert got[2] == want[2]
        np.testing.assert_array_equal(got[1], want[1])
        np.testing.assert_array_equal(got[0], want[0])  # bitwise, not approximately
