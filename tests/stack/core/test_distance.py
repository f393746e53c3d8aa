"""The exact distance transform (stack.core.distance): scipy's values bit for bit, the same on every call."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from stack.core.distance import exact_distance_cells


@pytest.mark.parametrize(("shape", "density"), [((37, 37), 0.05), ((60, 80), 0.01), ((200, 200), 0.002)])
def test_equals_scipy_bit_for_bit(shape: tuple[int, int], density: float) -> None:
    rng = np.random.default_rng(shape[0])
    for _ in range(5):
        free = rng.random(shape) > density
        free[0, 0] = False  # at least one obstacle
        got = exact_distance_cells(free)
        assert got.dtype == np.float64
        assert got.tobytes() == ndimage.distance_transform_edt(free).tobytes()


def test_the_same_on_every_call_with_fresh_buffers() -> None:
    rng = np.random.default_rng(1)
    free = rng.random((37, 37)) > 0.08
    first = exact_distance_cells(free).tobytes()
    for k in range(200):
        junk = [rng.random(int(rng.integers(1, 4000))) for _ in range(3)]  # churn the heap between calls
        assert exact_distance_cells(np.array(free, copy=True)).tobytes() == first, k
        del junk


def test_no_obstacle_and_bad_input() -> None:
    free = np.ones((4, 5), bool)
    assert exact_distance_cells(free).tobytes() == ndimage.distance_transform_edt(free).tobytes()
    with pytest.raises(ValueError, match="2D"):
        exact_distance_cells(np.ones(5, bool))
