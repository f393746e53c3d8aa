"""Gaussian elevation fusion against brute-force references: Kalman products, the Mahalanobis replacement,
the sensor noise models, spreading along rays and graded free-space evidence."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import ndtr

from stack.core.messages import CameraIntrinsics
from stack.mapping import DepthView, ElevationMap, ElevationMapConfig
from stack.mapping.fusion import (
    confident_heights,
    kalman_fuse,
    merge_runs,
    share_variance,
    spread_along_rays,
)
from stack.mapping.noise import PointNoise, mono_range_sigma, optical_depth, point_noise
from stack.mapping.visibility import free_space_evidence
from stack.perception.mono.rescale import inverse_depth_sigma


def _product_of_gaussians(z: np.ndarray, r: np.ndarray) -> tuple[float, float]:
    """Closed form of the product of N Gaussians N(z_i, r_i): precision-weighted mean, 1 / sum precisions."""
    w = 1.0 / r
    return float((w * z).sum() / w.sum()), float(1.0 / w.sum())


def _certain(n: int, var: np.ndarray | float) -> PointNoise:
    """Noise of points with height variance ``var`` and no horizontal uncertainty."""
    return PointNoise(
        height_var=np.broadcast_to(np.asarray(var, dtype=np.float32), (n,)).copy(),
        horizontal_sigma=np.zeros(n, dtype=np.float32),
        ray_xy=np.tile(np.array([1.0, 0.0], dtype=np.float32), (n, 1)),
    )


def test_kalman_fusion_of_n_observations_is_the_product_of_gaussians() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        n = int(rng.integers(2, 12))
        z = rng.normal(0.5, 0.05, n)
        r = rng.uniform(0.001, 0.05, n)
        mu, var = np.array([np.nan]), np.array([np.nan])
        for zi, ri in zip(z, r, strict=True):
            mu, var, replaced = kalman_fuse(mu, var, np.array([zi]), np.array([ri]), bound=1e9)
            assert not replaced.any()
        ref_mu, ref_var = _product_of_gaussians(z, r)
        assert mu[0] == pytest.approx(ref_mu, rel=1e-9) and var[0] == pytest.approx(ref_var, rel=1e-9)


def test_map_cell_after_n_scans_is_the_product_of_gaussians() -> None:
    cfg = ElevationMapConfig(length=10.0, resolution=0.5, fusion="gaussian", mahalanobis_bound=50.0)
    emap = ElevationMap(cfg)
    z = np.array([0.62, 0.55, 0.71, 0.58, 0.66])
    r = np.array([0.01, 0.02, 0.005, 0.04, 0.01])
    for k, (zi, ri) in enumerate(zip(z, r, strict=True)):
        # the cell's highest point carries the scan's observation; the lower one is never averaged in
        pts = np.array([[1.2, 1.2], [1.3, 1.1]])
        emap.fuse(pts, np.array([zi, 0.1]), np.zeros(2), _certain(2, [ri, 1e-4]).take, float(k))
    (i, j) = emap.cell_of([[1.2, 1.2]])[0]
    ref_mu, ref_var = _product_of_gaussians(z, r)
    assert emap.layer("obstacle_height")[i, j] == pytest.approx(ref_mu, rel=1e-5)
    assert emap.layer("height_variance")[i, j] == pytest.approx(ref_var, rel=1e-5)
    assert emap.layer("observations")[i, j] == len(z)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_replacement_fires_exactly_past_the_mahalanobis_bound(side: float) -> None:
    mu, var, r, bound = 0.5, 0.01, 0.03, 3.0
    edge = bound * math.sqrt(var + r)  # 0.6
    for dz, expect in ((edge * (1 - 1e-6), False), (edge * (1 + 1e-6), True)):
        z = mu + side * dz
        m, v, replaced = kalman_fuse(
            np.array([mu]), np.array([var]), np.array([z]), np.array([r]), bound=bound
        )
        assert bool(replaced[0]) is expect
        if expect:
            assert m[0] == z and v[0] == r
        else:
            assert m[0] == pytest.approx((r * mu + var * z) / (var + r)) and v[0] == pytest.approx(
                var * r / (var + r)
            )


def test_a_removed_obstacle_is_replaced_by_ground_in_one_scan_while_noise_is_fused() -> None:
    cfg = ElevationMapConfig(length=10.0, resolution=0.5, fusion="gaussian")
    emap = ElevationMap(cfg)
    p = np.array([[2.2, 0.2]])
    for k in range(5):
        emap.fuse(p, np.array([1.0 + 0.01 * (-1) ** k]), np.zeros(1), _certain(1, 0.03**2).take, float(k))
    (i, j) = emap.cell_of(p)[0]
    assert emap.layer("obstacle_height")[i, j] == pytest.approx(1.0, abs=0.01)
    emap.fuse(p, np.array([0.02]), np.zeros(1), _certain(1, 0.03**2).take, 5.0)  # the rock is gone
    assert emap.layer("obstacle_height")[i, j] == pytest.approx(0.02)


def test_noise_models() -> None:
    z = np.array([1.0, 5.0, 10.0, 20.0])
    assert mono_range_sigma(z, 0.01) == pytest.approx(z**2 * 0.01)
    pts = np.array([[10.0, 0.0, 1.0], [0.0, 0.0, -4.0], [3.0, 4.0, 1.0 - 12.0]])
    noise = point_noise(pts, np.array([0.0, 0.0, 1.0]), np.array([0.5, 0.2, 0.13]), height_sigma_min=0.03)
    # level ray: all of the range noise is horizontal; vertical ray: all of it in the height
    assert noise.height_var[0] == pytest.approx(0.03**2) and noise.horizontal_sigma[0] == pytest.approx(0.5)
    assert noise.height_var[1] == pytest.approx(0.2**2 + 0.03**2) and noise.horizontal_sigma[1] < 1e-6
    # oblique ray (3, 4, -12) / 13: the covariance sigma_r^2 u u^T splits into its ground track and height
    assert noise.horizontal_sigma[2] == pytest.approx(0.13 * 5 / 13, rel=1e-5)
    assert noise.height_var[2] == pytest.approx((0.13 * 12 / 13) ** 2 + 0.03**2, rel=1e-5)
    assert noise.ray_xy[2] == pytest.approx([0.6, 0.8])
    T = np.eye(4)
    T[:3, :3] = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]  # optical z along odom +x
    T[:3, 3] = [1.0, 2.0, 0.5]
    assert optical_depth(np.array([[6.0, 9.0, -3.0]]), T) == pytest.approx([5.0])


def test_inverse_depth_sigma_is_the_robust_residual_spread() -> None:
    rng = np.random.default_rng(0)
    d = rng.uniform(2.0, 20.0, 4000)
    pred = 1.0 / d + rng.normal(0.0, 0.004, len(d))
    pred[:200] += 0.5  # 5 % gross outliers barely move it
    assert inverse_depth_sigma(d, pred) == pytest.approx(0.004, rel=0.1)
    assert inverse_depth_sigma(np.array([1.0]), np.array([1.0])) is None


def test_spreading_masses_match_the_gaussian_over_each_cell() -> None:
    sigma, res, n_sig = 0.8, 0.25, 2.0
    xy, src, mass = spread_along_rays(
        np.array([[10.0, 0.3]]), np.array([sigma]), np.array([[1.0, 0.0]]), n_sigmas=n_sig, step=res / 4
    )
    assert (src == 0).all() and xy[:, 1] == pytest.approx(0.3)
    assert xy[0, 0] == pytest.approx(10.0 - n_sig * sigma) and xy[-1, 0] == pytest.approx(
        10.0 + n_sig * sigma
    )
    cell = np.floor(xy[:, 0] / res).astype(np.int64)
    s, c, m = merge_runs(src, cell, mass)
    assert len(np.unique(c)) == len(c)  # one run per cell crossed
    # brute force: the Gaussian's mass between each cell's edges (clipped to the sampled interval)
    lo = np.maximum(c * res, 10.0 - n_sig * sigma - 0.5 * (xy[1, 0] - xy[0, 0]))
    hi = np.minimum((c + 1) * res, 10.0 + n_sig * sigma + 0.5 * (xy[1, 0] - xy[0, 0]))
    ref = ndtr((hi - 10.0) / sigma) - ndtr((lo - 10.0) / sigma)
    # a sample's whole interval goes to the cell of its centre: off by at most one sample's peak mass
    spacing = xy[1, 0] - xy[0, 0]
    assert m == pytest.approx(ref, abs=spacing / (sigma * math.sqrt(2 * math.pi)))
    assert m.sum() == pytest.approx(ref.sum(), abs=1e-9)
    # a point surer than a sample step stays whole in its own cell
    xy1, _, m1 = spread_along_rays(
        np.array([[1.0, 1.0]]), np.array([0.01]), np.array([[0.0, 1.0]]), n_sigmas=n_sig, step=res / 2
    )
    assert xy1 == pytest.approx(np.array([[1.0, 1.0]])) and m1 == pytest.approx([1.0])


def test_share_variance_and_confidence() -> None:
    assert share_variance(np.array([0.01]), np.array([1.0]), np.array([1.0])) == pytest.approx([0.01])
    v = share_variance(np.array([0.01, 0.01]), np.array([1.0, 1.0]), np.array([0.5, 0.1]))
    assert v == pytest.approx([(0.01 + 0.5) / 0.5, (0.01 + 0.9) / 0.1])
    mu = np.array([0.5, 0.5, np.nan, 0.0], dtype=np.float32)
    var = np.array([0.01, 0.2, np.nan, 0.3], dtype=np.float32)
    h, unc = confident_heights(mu, var, k=1.0, max_sigma=0.3)
    assert h[0] == pytest.approx(0.4) and np.isnan(h[1:]).all()
    assert unc.tolist() == [False, True, False, True]


def test_a_far_camera_point_spreads_over_its_ray_and_is_not_yet_certain() -> None:
    cfg = ElevationMapConfig(length=30.0, resolution=0.5, fusion="gaussian", spread_sigmas=2.0)
    sensor = np.array([0.0, 0.0, 1.0])
    far, near = np.array([[12.1, 0.1, 1.0]]), np.array([[2.1, 1.1, 1.0]])
    for pts in (far, near):
        # a 1 m obstacle top seen level at inverse-depth sigma 0.005: range sigma 0.73 m far, 0.03 m near
        sig = mono_range_sigma(np.linalg.norm(pts - sensor, axis=1), 0.005)
        emap = ElevationMap(cfg)
        emap.fuse(
            pts[:, :2],
            np.array([1.0]),
            np.zeros(1),
            point_noise(pts, sensor, sig, height_sigma_min=0.03).take,
            0.0,
        )
        known = np.isfinite(emap.layer("obstacle_height"))
        var = emap.layer("height_variance")
        i, j = emap.cell_of(pts[:, :2])[0]
        h, _ = confident_heights(emap.layer("obstacle_height"), var, k=1.0, max_sigma=10.0)
        if pts is far:
            # ~4 sigma = 2.9 m of ray at 0.5 m cells, all on the ray's row; the own cell holds a share only
            assert known.sum() >= 6 and (np.flatnonzero(known.any(axis=1)) == i).all()
            assert var[i, j] > 0.5 and not (h[known] >= 0.3).any()
        else:
            assert known.sum() == 1 and var[i, j] < 0.01 and h[i, j] > 0.9


def test_free_space_evidence_is_graded_by_the_ray_sigma() -> None:
    k = CameraIntrinsics()
    T = np.eye(4)
    T[:3, :3] = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
    T[:3, 3] = [0.0, 0.0, 0.5]
    emap = ElevationMap(ElevationMapConfig(length=20.0, resolution=0.5, fusion="gaussian"))
    emap.update(np.array([[4.25, 0.25]]), np.array([0.4]), np.array([0.0]), 1.0)  # a stored obstacle
    view = DepthView(np.full((k.height, k.width), 5.0, dtype=np.float32), k, T)  # a wall 5 m ahead
    weights = []
    for inv_sigma in (0.005, 0.05):
        cells, w = free_space_evidence(emap, view, 2.0, min_height=0.3, inverse_depth_sigma=inv_sigma)
        assert len(cells) == 1
        weights.append(float(w[0]))
    # the rays end 0.5-1 m behind the column (top at 4.0-4.5 m): sure at a 0.125 m depth sigma; at 1.25 m
    # (a ten times worse fit, or a wall 3.2 times as far) they may as well have ended at the column
    assert weights[0] > 0.99
    ref = 2 * ndtr((5.0 - 4.49) / 1.25) - 1  # the nearest sample decides
    assert weights[1] == pytest.approx(ref, abs=0.02)
    near_wall = DepthView(np.full((k.height, k.width), 3.0, dtype=np.float32), k, T)
    assert len(free_space_evidence(emap, near_wall, 2.0, min_height=0.3, inverse_depth_sigma=0.005)[0]) == 0
