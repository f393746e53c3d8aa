"""The local gain field: a smooth correction of the affine fit from the sparse points' residuals."""

from __future__ import annotations

import numpy as np
import pytest

from stack.perception import MonoPerception, MonoPerceptionConfig
from stack.perception.mono import fit_gain_field

H, W = 360, 640


def _smooth_error(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A known low-frequency log error of inverse depth (+-15 %, one period across the image)."""
    return 0.15 * np.sin(2 * np.pi * u / W) * np.cos(np.pi * v / H)


def test_field_recovers_a_smooth_error_from_scattered_points() -> None:
    rng = np.random.default_rng(0)
    uv = rng.uniform([0, 0], [W - 1, H - 1], size=(150, 2))
    field = fit_gain_field(uv, _smooth_error(uv[:, 0], uv[:, 1]), (H, W), sigma_px=40.0, prior_weight=1.0)
    assert field is not None and field.n_points == 150
    v, u = np.mgrid[0:H, 0:W]
    truth = _smooth_error(u, v)
    err = np.abs(np.log(field.full()) - truth)
    assert field.full().shape == (H, W)
    # a kernel regression flattens the peaks (sigma 40 px: -7 %), the prior shrinks it (~6 points' weight
    # against 1: -13 %) and it is biased at the image border; it still removes most of the error
    assert err.mean() < 0.4 * np.abs(truth).mean()
    assert err[40:-40, 40:-40].mean() < 0.3 * np.abs(truth).mean()
    assert err.max() < 0.08


def test_the_correction_fades_where_no_point_is_near() -> None:
    uv = np.array([[50.0, 50.0], [60.0, 40.0], [40.0, 60.0]])
    field = fit_gain_field(uv, np.full(3, 0.2), (H, W), sigma_px=40.0, prior_weight=1.0)
    log_g = np.log(field.full())
    assert log_g[50, 50] == pytest.approx(0.2 * 3 / (3 + 1), abs=0.02)  # three points against the prior
    assert abs(log_g[300, 600]) < 1e-3


def test_an_outlier_point_is_dropped_and_huge_residuals_are_ignored() -> None:
    rng = np.random.default_rng(1)
    uv = rng.uniform([0, 0], [W - 1, H - 1], size=(100, 2))
    r = np.zeros(100)
    r[0] = 0.4  # one point on a blurred border: far from its neighbours' residuals
    r[1] = 2.0  # beyond max_abs_log
    field = fit_gain_field(uv, r, (H, W), sigma_px=40.0, prior_weight=1.0)
    assert field.n_points == 98
    assert np.abs(field.log_gain).max() < 1e-9
    assert fit_gain_field(uv[:1], np.array([np.nan]), (H, W), sigma_px=40.0, prior_weight=1.0) is None


class _Disparity:
    """A depth model returning a fixed disparity."""

    name = "fixed"

    def __init__(self, disparity: np.ndarray) -> None:
        self.disparity = disparity

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        return self.disparity


def test_the_pipeline_with_the_gain_cuts_the_depth_error_of_a_smoothly_wrong_network() -> None:
    from stack.core import CameraFrame, CameraIntrinsics, SparseDepthPoints

    k = CameraIntrinsics()
    v, u = np.mgrid[0 : k.height, 0 : k.width].astype(np.float32)
    depth = np.where(v > k.cy + 1, k.fy * 0.76 / np.maximum(v - k.cy, 1e-3), np.inf).astype(np.float32)
    depth = np.minimum(depth, 25.0)
    disparity = (25.0 * np.exp(_smooth_error(u, v)) / depth + 0.8).astype(np.float32)
    rng = np.random.default_rng(2)
    pts = rng.uniform([0, k.cy + 10], [k.width - 1, k.height - 1], size=(150, 2))
    d = depth[np.rint(pts[:, 1]).astype(int), np.rint(pts[:, 0]).astype(int)]
    sparse = SparseDepthPoints(t=0.0, uv=pts, depth=d.astype(np.float64), source="external")
    frame = CameraFrame(t=0.0, frame="camera", rgb=np.zeros((*depth.shape, 3), np.uint8), intrinsics=k)
    errs = {}
    for on in (False, True):
        cfg = MonoPerceptionConfig(edge_mask=False, smoothing=False, local_gain=on)
        out, info = MonoPerception(cfg, _Disparity(disparity)).depth(frame, sparse)
        ok = np.isfinite(out) & (depth < 20.0)
        errs[on] = float(np.mean(np.abs(out[ok] - depth[ok]) / depth[ok]))
        assert ("gain_points" in info) is on
    assert errs[True] < 0.6 * errs[False]  # 0.046 against 0.086
