from __future__ import annotations

import numpy as np
import pytest

from app.perf._depth_metrics import oracle_metrics
from stack.core import CameraFrame, CameraIntrinsics, SparseDepthPoints
from stack.perception import (
    MonoPerception,
    MonoPerceptionConfig,
    SimulatedDepthConfig,
    SimulatedDepthModel,
    VinsSimConfig,
    VinsSimulatedSource,
    external_points,
    stcd_points,
)

K = CameraIntrinsics()
SCALE, SHIFT = 25.0, 0.8  # the stand-in's defaults


def _scene(box_depth: float = 4.0) -> CameraFrame:
    """A ground plane seen from 0.76 m plus a fronto-parallel box; textured so corners exist."""
    h, w = K.height, K.width
    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    with np.errstate(divide="ignore"):
        depth = np.where(v > K.cy + 1, K.fy * 0.76 / (v - K.cy), np.inf).astype(np.float32)
    box = (u > 250) & (u < 400) & (v > 80) & (v < 200)
    depth[box] = box_depth
    labels = np.where(np.isfinite(depth), 1, 0).astype(np.uint8)
    labels[box] = 2
    rng = np.random.default_rng(0)
    rgb = np.repeat((rng.random((h // 8, w // 8)) * 255).astype(np.uint8), 8, 0).repeat(8, 1)
    rgb = np.stack([rgb] * 3, axis=-1)
    return CameraFrame(t=0.0, frame="camera", rgb=rgb, intrinsics=K, depth=depth, labels=labels)


def _exact_model():
    cfg = SimulatedDepthConfig(
        scale_drift_std=0,
        shift_drift_std=0,
        edge_blur_px=0,
        grass_blur_px=0,
        lowfreq_rel_scale=0,
        noise_rel_std=0,
    )
    return SimulatedDepthModel(cfg)


def test_rescaled_depth_recovers_the_metric_scene():
    frame = _scene()
    pipe = MonoPerception(MonoPerceptionConfig(smoothing=False), _exact_model())
    cloud = pipe.process(frame, stcd_points(frame), np.eye(4))
    assert cloud.info["scale"] == pytest.approx(1 / SCALE, rel=1e-3)
    assert cloud.info["shift"] == pytest.approx(-SHIFT / SCALE, abs=1e-4)
    assert cloud.info["model"] == "standin" and not cloud.info["fit_kept_previous"]
    ok = np.isfinite(pipe.last_depth)
    np.testing.assert_allclose(pipe.last_depth[ok], frame.depth[ok], rtol=1e-3)
    assert cloud.points.shape[0] == ok.sum() and cloud.labels is not None


def test_edge_pixels_are_excluded_from_output_and_fit():
    frame = _scene()
    on = MonoPerception(MonoPerceptionConfig(edge_mask=True), _exact_model())
    off = MonoPerception(MonoPerceptionConfig(edge_mask=False), _exact_model())
    sparse = stcd_points(frame)
    on.process(frame, sparse, np.eye(4))
    off.process(frame, sparse, np.eye(4))
    border = np.isinf(on.last_depth) & np.isfinite(off.last_depth)
    assert border[100:165, 251:255].mean() > 0.8  # the box's own pixels along its left border removed
    assert border[260:, :].mean() < 0.05  # the ground ramp is not an edge


def test_few_points_keep_the_previous_fit_and_garbage_never_crashes():
    frame = _scene()
    pipe = MonoPerception(MonoPerceptionConfig(), _exact_model())
    first = pipe.process(frame, None, np.eye(4))
    assert len(first.points) == 0 and first.info["fit_kept_previous"] and "empty" in first.info
    good = pipe.process(frame, stcd_points(frame), np.eye(4))
    few = SparseDepthPoints(t=0.0, uv=np.array([[10.0, 300.0]] * 10), depth=np.ones(10) * 3)
    nan = SparseDepthPoints(t=0.0, uv=np.full((80, 2), np.nan), depth=np.full(80, np.nan))
    for sparse in (few, nan, external_points(0.0, np.zeros((0, 2)), np.zeros(0))):
        c = pipe.process(frame, sparse, np.eye(4))
        assert c.info["fit_kept_previous"]
        assert (c.info["scale"], c.info["shift"]) == (good.info["scale"], good.info["shift"])
        assert len(c.points) == len(good.points)


def test_smoothing_toggle_resets_and_alpha_applies_live():
    frame = _scene()
    pipe = MonoPerception(MonoPerceptionConfig(smoothing_alpha=0.8), _exact_model())
    sparse = stcd_points(frame)
    pipe.process(frame, sparse, np.eye(4))
    doubled = SparseDepthPoints(t=0.0, uv=sparse.uv, depth=sparse.depth * 2.0)  # a SLAM scale jump
    c = pipe.process(frame, doubled, np.eye(4))
    s0 = 1 / SCALE
    assert c.info["scale"] == pytest.approx(0.8 * s0 + 0.2 * s0 / 2, rel=1e-3)
    pipe.config = pipe.config.model_copy(update={"smoothing": False})
    c = pipe.process(frame, doubled, np.eye(4))
    assert c.info["scale"] == pytest.approx(s0 / 2, rel=1e-3)


def test_nan_disparity_is_tolerated():
    """NaN pixels in an otherwise valid disparity: the fit still succeeds, the other pixels give finite points
    and the NaN pixels give none."""
    frame = _scene()
    exact = _exact_model()
    nan = np.zeros((K.height, K.width), bool)
    nan[300:310] = True  # a band of rows
    nan[:, 100:180] = True  # and a band of columns
    u0, u1 = 100, 180

    class PartlyNaN:
        name = "partly_nan"

        def predict(self, rgb):
            d = exact.predict_frame(frame).copy()
            d[nan] = np.nan
            return d

    pipe = MonoPerception(MonoPerceptionConfig(smoothing=False), PartlyNaN())
    c = pipe.process(frame, stcd_points(frame), np.eye(4))
    assert c.info["n_nonfinite_disparity"] == nan.sum()
    assert len(c.points) > 10_000 and np.all(np.isfinite(c.points))
    assert not np.isfinite(pipe.last_depth[nan]).any()  # no depth, hence no point, from a NaN pixel
    assert len(c.points) == np.isfinite(pipe.last_depth).sum()
    # the points are in the optical frame (T = I): none projects into the NaN column band
    u = K.fx * c.points[:, 0] / c.points[:, 2] + K.cx
    assert not ((u > u0 + 0.5) & (u < u1 - 1.5)).any()


def test_standin_effects_and_determinism():
    frame = _scene()
    d_exact = _exact_model().predict_frame(frame)
    fin = np.isfinite(frame.depth)
    np.testing.assert_allclose(d_exact[fin], SCALE / frame.depth[fin] + SHIFT, rtol=1e-5)
    a = SimulatedDepthModel(SimulatedDepthConfig(seed=3))
    b = SimulatedDepthModel(SimulatedDepthConfig(seed=3))
    np.testing.assert_array_equal(a.predict_frame(frame), b.predict_frame(frame))
    blurred = SimulatedDepthModel(SimulatedDepthConfig(lowfreq_rel_scale=0, noise_rel_std=0)).predict_frame(
        frame
    )
    row = blurred[140, 230:270]
    lo, hi = row[0], row[-1]
    rise = np.flatnonzero((row > lo + 0.1 * (hi - lo)) & (row < lo + 0.9 * (hi - lo)))
    assert 4 <= len(rise) <= 8  # ~6 px wide border at 640 x 360
    absrel, delta1 = oracle_metrics(SimulatedDepthModel().predict_frame(frame), frame.depth)
    assert 0.02 < absrel < 0.2 and 0.8 < delta1 < 0.999
    with pytest.raises(ValueError):
        a.predict(frame.rgb)


def test_vins_sim_source_noise_dropouts_and_lost_frames():
    frame = _scene()
    src = VinsSimulatedSource(VinsSimConfig(frame_dropout=0.5, seed=1))
    counts = [len(src.points(frame).depth) for _ in range(20)]
    assert 0 in counts and max(counts) > 0
    clean = stcd_points(frame)
    jumpy = VinsSimulatedSource(
        VinsSimConfig(scale_jump_prob=1.0, scale_jump_std=0.5, frame_dropout=0, seed=2)
    )
    pts = jumpy.points(frame)
    assert len(pts.depth) < len(clean.depth) or not np.allclose(np.median(pts.depth), np.median(clean.depth))
    assert np.all(pts.depth > 0) and np.all(clean.depth < 20.0)


def test_the_frame_reports_its_inverse_depth_sigma_from_its_metric_points():
    frame = _scene()
    exact = MonoPerception(MonoPerceptionConfig(smoothing=False), _exact_model())
    sigma_exact = exact.process(frame, stcd_points(frame), np.eye(4)).info["inv_depth_sigma"]
    noisy_model = SimulatedDepthModel(
        SimulatedDepthConfig(scale_drift_std=0, shift_drift_std=0, noise_rel_std=0.05)
    )
    noisy = MonoPerception(MonoPerceptionConfig(smoothing=False, local_gain=False), noisy_model)
    sigma_noisy = noisy.process(frame, stcd_points(frame), np.eye(4)).info["inv_depth_sigma"]
    assert 0.0 <= sigma_exact < 1e-3 < sigma_noisy  # 1/m; the fit residuals, not the rendered depth
