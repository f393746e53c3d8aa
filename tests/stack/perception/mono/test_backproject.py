from __future__ import annotations

import numpy as np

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
