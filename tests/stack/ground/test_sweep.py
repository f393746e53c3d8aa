"""The compiled spring relaxation (both kernels) against a plain row-major sweep in the authors' order."""

from __future__ import annotations

import numpy as np
import pytest

from stack.ground.config import DOUBLE_MOVE, SINGLE_MOVE
from stack.ground.neighbours import NEIGHBOUR_OFFSETS
from stack.ground.sweep import relax_cloth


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


@pytest.mark.parametrize("shape", [(1, 1), (3, 17), (9, 4), (14, 23), (26, 11), (5, 6), (12, 40)])
@pytest.mark.parametrize("rigidness", [1, 3])
@pytest.mark.parametrize("layout", ["skewed", "row-major"])
def test_kernel_is_bitwise_the_row_major_sweep(shape: tuple[int, int], rigidness: int, layout: str) -> None:
    """Both kernels' wavefront order (fronts x + 5 y = t, each front's particles back to back, four at a
    time in the skewed one) changes nothing, to the bit."""
    rng = np.random.default_rng(shape[0] * 100 + shape[1] + rigidness)
    ny, nx = shape
    x, y = np.meshgrid(np.linspace(0.0, 5.0, nx), np.linspace(0.0, 5.0, ny))
    terrain = 0.8 * np.sin(1.3 * x) * np.cos(0.9 * y) + rng.normal(0.0, 0.05, shape)
    terrain[rng.random(shape) < 0.08] += 1.5  # spikes that pin particles early
    start = np.full(shape, terrain.min() - 0.05)
    kw = dict(double=DOUBLE_MOVE[rigidness], single=SINGLE_MOVE[rigidness], disp=0.02, keep=0.99, stop=0.005)
    warm = terrain - rng.uniform(0.0, 0.4, shape)  # a warm start: uneven, some particles above the terrain
    runs = ((1, start, start), (7, start, start), (60, start, start), (60, warm, warm - 0.01))
    for budget, begin, previous in runs:
        want = sweep(terrain, begin, previous, max_iterations=budget, **kw)
        got = relax_cloth(terrain, begin, previous, max_iterations=budget, layout=layout, **kw)
        assert got[2] == want[2]
        np.testing.assert_array_equal(got[1], want[1])
        np.testing.assert_array_equal(got[0], want[0])  # bitwise, not approximately


def test_auto_layout_falls_back_to_the_row_major_kernel(monkeypatch: pytest.MonkeyPatch) -> None:
    """A cloth whose skewed arrays would pass SKEWED_MAX_BYTES runs the row-major kernel, same cloth."""
    from stack.ground import skewed
    from stack.ground import sweep as sweep_module

    terrain = np.random.default_rng(3).normal(0.0, 0.3, (20, 30))
    start = np.full(terrain.shape, terrain.min() - 0.05)
    kw = dict(double=DOUBLE_MOVE[2], single=SINGLE_MOVE[2], disp=0.02, keep=0.99, stop=0.005)
    kw["max_iterations"] = 40
    calls: list[str] = []
    monkeypatch.setattr(skewed, "simulate_skewed", lambda *a: calls.append("skewed") or (None, None, 0))
    relax_cloth(terrain, start, start, **kw)
    assert calls == ["skewed"]
    monkeypatch.setattr(sweep_module, "SKEWED_MAX_BYTES", skewed.skewed_bytes(terrain.shape) - 1)
    got = relax_cloth(terrain, start, start, **kw)  # the row-major kernel: not recorded
    assert calls == ["skewed"]
    np.testing.assert_array_equal(got[0], sweep(terrain, start, start, **kw)[0])


def test_unknown_layout_is_refused() -> None:
    with pytest.raises(ValueError, match="layout"):
        grid = np.zeros((2, 2))
        kw = dict(double=0.3, single=0.2, disp=0.01, keep=0.99, stop=0.005, max_iterations=1)
        relax_cloth(grid, grid, grid, layout="diagonal", **kw)
