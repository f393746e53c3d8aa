from __future__ import annotations

import numpy as np
import pytest

from stack.perception.mono import edge_mask


@pytest.mark.parametrize("detector", ["sobel", "canny"])
def test_mask_covers_a_step_edge_and_not_a_smooth_ramp(detector):
    h, w = 120, 200
    v, u = np.mgrid[0:h, 0:w]
    disp = 5.0 + 0.02 * v  # a smooth ramp (the ground)
    disp = disp + np.where((u >= 80) & (u < 140) & (v < 70), 4.0, 0.0)  # a near box
    mask = edge_mask(disp.astype(np.float32), detector=detector, dilation_px=3)
    assert mask[30:60, 78:82].mean() > 0.9  # left border of the box
    assert mask[30:60, 138:142].mean() > 0.9  # right border
    assert mask[90:, :].mean() < 0.02  # ramp only
    assert mask[20:50, 95:125].mean() < 0.02  # inside the box


def test_dilation_radius_widens_the_mask():
    disp = np.zeros((60, 100), np.float32)
    disp[:, 50:] = 10.0
    disp += 1.0
    narrow = edge_mask(disp, dilation_px=0).sum(axis=1).mean()
    wide = edge_mask(disp, dilation_px=5).sum(axis=1).mean()
    assert wide == pytest.approx(narrow + 10, abs=1.0)


def test_constant_and_nan_disparities_give_empty_masks():
    assert not edge_mask(np.ones((40, 40), np.float32)).any()
    assert not edge_mask(np.full((40, 40), np.nan, np.float32)).any()


def test_far_side_dilation_widens_only_the_background_side():
    disp = np.full((60, 100), 2.0, np.float32)  # background (far: low disparity) on the left
    disp[:, 50:] = 10.0  # a near object on the right
    sym = edge_mask(disp, dilation_px=3)
    asym = edge_mask(disp, dilation_px=3, far_side_px=4)
    row_sym, row_asym = np.flatnonzero(sym[30]), np.flatnonzero(asym[30])
    assert row_asym.max() == row_sym.max()  # the object's side is unchanged
    assert row_asym.min() == row_sym.min() - 4  # the background side grows by far_side_px


def test_compiled_8_bit_scaling_equals_the_numpy_formula():
    from stack.perception.mono.edges import _to_u8

    rng = np.random.default_rng(11)
    d = rng.normal(2.0, 1.5, (73, 121)).astype(np.float32)
    d[rng.random(d.shape) < 0.05] = np.nan
    d[rng.random(d.shape) < 0.02] = np.inf
    d[rng.random(d.shape) < 0.02] = -np.inf
    finite = np.isfinite(d)
    lo, hi = np.percentile(d[::2, ::2][finite[::2, ::2]], [1.0, 99.9])
    ref = np.clip((np.where(finite, d, lo) - lo) * (255.0 / (hi - lo)), 0, 255).astype(np.uint8)
    out = _to_u8(d)
    assert out.dtype == np.uint8 and np.array_equal(out, ref)
    assert 0 < (out == 0).mean() < 0.2 and (out == 255).any()
