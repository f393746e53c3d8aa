from __future__ import annotations

import numpy as np
import pytest

from stack.core import CameraIntrinsics, Pose3D
from stack.perception import backproject


def test_backprojection_of_a_fronto_parallel_plane_into_odom():
    K = CameraIntrinsics(width=64, height=36, fx=50.0, fy=50.0, cx=32.0, cy=18.0)
    depth = np.full((36, 64), 4.0, np.float32)
    depth[0, :] = np.inf
    depth[1, :] = 25.0  # beyond max depth
    # optical frame (z forward, x right, y down) of a camera at (1, 2, 0.5) looking along odom +x
    R = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = [1.0, 2.0, 0.5]
    pts, idx = backproject(depth, K, T, max_depth=20.0)
    assert pts.shape == (34 * 64, 3) and pts.dtype == np.float32
    np.testing.assert_allclose(pts[:, 0], 5.0, atol=1e-5)  # plane x = 1 + 4
    rows, cols = idx // 64, idx % 64
    np.testing.assert_allclose(pts[:, 1], 2.0 - (cols - 32.0) * 4.0 / 50.0, atol=1e-5)
    np.testing.assert_allclose(pts[:, 2], 0.5 - (rows - 18.0) * 4.0 / 50.0, atol=1e-5)
    sub, _ = backproject(depth, K, Pose3D().matrix(), stride=4)
    assert len(sub) == len(range(0, 36, 4)[1:]) * 16  # row 0 is sky


def test_valid_mask_restricts_points():
    K = CameraIntrinsics(width=8, height=4, fx=5.0, fy=5.0, cx=4.0, cy=2.0)
    valid = np.zeros((4, 8), bool)
    valid[2, 3] = True
    pts, idx = backproject(np.ones((4, 8), np.float32), K, np.eye(4), valid=valid)
    assert idx.tolist() == [2 * 8 + 3]
    np.testing.assert_allclose(pts[0], [-0.2, 0.0, 1.0], atol=1e-6)


def _numpy_backproject(depth, K, T, max_depth, stride):
    """The vectorised numpy back-projection the compiled kernel must reproduce bit for bit."""
    h, w = depth.shape
    d = depth[::stride, ::stride]
    rows, cols = np.nonzero(np.isfinite(d) & (d > 0.0) & (d <= max_depth))
    rows, cols = rows * stride, cols * stride
    z = depth[rows, cols].astype(np.float32)
    a = (cols.astype(np.float32) - np.float32(K.cx)) / np.float32(K.fx)
    b = (rows.astype(np.float32) - np.float32(K.cy)) / np.float32(K.fy)
    T = np.asarray(T, dtype=np.float32)
    pts = np.stack([z * (T[k, 0] * a + T[k, 1] * b + T[k, 2]) + T[k, 3] for k in range(3)], axis=1)
    return pts, rows * w + cols


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("stride", [1, 3])
def test_compiled_backprojection_equals_the_numpy_formula_bit_for_bit(dtype, stride):
    rng = np.random.default_rng(4)
    K = CameraIntrinsics(width=97, height=61, fx=71.3, fy=69.9, cx=48.2, cy=30.7)
    depth = rng.uniform(-1.0, 30.0, (61, 97)).astype(dtype)
    depth[rng.random(depth.shape) < 0.1] = np.inf
    depth[rng.random(depth.shape) < 0.05] = np.nan
    depth[0, :5] = np.float32(7.3)  # exactly at a bound that is not a float32 number
    T = Pose3D(1.5, -2.0, 0.7, 0.1, -0.2, 0.8).matrix() @ np.array(
        [[0.0, 0.0, 1.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    )
    pts, idx = backproject(depth, K, T, max_depth=7.3, stride=stride)
    ref_pts, ref_idx = _numpy_backproject(depth, K, T, 7.3, stride)
    assert len(pts) > 100
    assert np.array_equal(idx, ref_idx) and idx.dtype == ref_idx.dtype
    assert np.array_equal(pts, ref_pts) and pts.dtype == np.float32
