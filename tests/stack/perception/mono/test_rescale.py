from __future__ import annotations

import numpy as np
import pytest

from stack.perception.mono import disparity_to_depth, fit_scale_shift, sample_bilinear


def test_bilinear_sampling_is_exact_on_a_linear_image():
    h, w = 20, 30
    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    img = 2.0 * u + 3.0 * v + 1.0
    uv = np.array([[3.25, 4.5], [0.0, 0.0], [29.0, 19.0], [10.7, 2.2]])
    np.testing.assert_allclose(sample_bilinear(img, uv), 2 * uv[:, 0] + 3 * uv[:, 1] + 1, rtol=1e-6)
    out = sample_bilinear(img, np.array([[-1.0, 2.0], [5.0, 19.5], [np.nan, 1.0]]))
    assert np.all(np.isnan(out))


def test_ransac_recovers_scale_and_shift_under_30_percent_outliers():
    rng = np.random.default_rng(1)
    n = 150
    depth = rng.uniform(1.0, 20.0, n)
    scale, shift = 0.04, -0.03
    disp = (1.0 / depth - shift) / scale * (1 + 0.01 * rng.standard_normal(n))
    inv = 1.0 / depth
    bad = rng.choice(n, int(0.3 * n), replace=False)
    inv[bad] = 1.0 / rng.uniform(0.5, 30.0, len(bad))
    fit = fit_scale_shift(disp, inv, rng=np.random.default_rng(0))
    assert fit is not None
    assert fit.scale == pytest.approx(scale, rel=0.03)
    assert fit.shift == pytest.approx(shift, abs=0.004)
    assert fit.n_inliers >= 0.65 * n
    # the plain least squares would be off: the robust fit matters
    A = np.stack([disp, np.ones(n)], 1)
    s_ls = np.linalg.lstsq(A, inv, rcond=None)[0][0]
    assert abs(s_ls - scale) > abs(fit.scale - scale)


def test_degenerate_inputs_give_no_fit():
    assert fit_scale_shift(np.array([1.0]), np.array([0.5])) is None
    assert fit_scale_shift(np.ones(60), np.linspace(0.1, 1, 60)) is None  # constant disparity
    assert fit_scale_shift(np.linspace(1, 2, 60), np.linspace(1, 0.1, 60)) is None  # negative scale


def test_disparity_to_depth_caps_at_max_depth():
    d = disparity_to_depth(np.array([[10.0, 1.0, -5.0]], np.float32), 0.1, 0.0, max_depth=5.0)
    assert d[0, 0] == pytest.approx(1.0) and np.isinf(d[0, 1]) and np.isinf(d[0, 2])
