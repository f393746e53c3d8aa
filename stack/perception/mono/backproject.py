"""Back-projection of a metric depth image to a point cloud in the odom frame."""

from __future__ import annotations

import numpy as np

from stack.core import CameraIntrinsics


def backproject(
    depth: np.ndarray,
    intrinsics: CameraIntrinsics,
    T_odom_cam: np.ndarray,
    *,
    max_depth: float = 20.0,
    stride: int = 1,
    valid: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Pinhole back-projection of z-depth.

    ``depth``: (H, W) metres (non-finite or <= 0 = no point); ``T_odom_cam``: 4x4 optical frame (z forward,
    x right, y down) -> odom; ``valid``: optional (H, W) bool of pixels allowed to produce a point; ``stride``
    keeps every ``stride``-th pixel in both directions. Returns (points (N, 3) float32 odom, flat pixel
    indices (N,) into the (H, W) image).
    """
    h, w = depth.shape
    d = depth[::stride, ::stride]
    ok = np.isfinite(d) & (d > 0.0) & (d <= max_depth)
    if valid is not None:
        ok &= valid[::stride, ::stride]
    rows, cols = np.nonzero(ok)
    rows = rows * stride
    cols = cols * stride
    z = depth[rows, cols].astype(np.float32)
    a = (cols.astype(np.float32) - np.float32(intrinsics.cx)) / np.float32(intrinsics.fx)
    b = (rows.astype(np.float32) - np.float32(intrinsics.cy)) / np.float32(intrinsics.fy)
    T = np.asarray(T_odom_cam, dtype=np.float32)
    pts = np.empty((len(z), 3), np.float32)
    for k in range(3):  # odom = R @ (z * (a, b, 1)) + t, column by column (faster than a BLAS call here)
        pts[:, k] = z * (T[k, 0] * a + T[k, 1] * b + T[k, 2]) + T[k, 3]
    return pts, rows * w + cols
