"""Back-projection of a metric depth image to a point cloud in the odom frame."""

from __future__ import annotations

import numba
import numpy as np

from stack.core import CameraIntrinsics


def _count(depth, stride, max_depth, valid, use_valid):  # pragma: no cover - compiled
    """Number of pixels on the ``stride`` lattice with a finite depth in (0, max_depth] (and valid)."""
    n = 0
    for r in range(0, depth.shape[0], stride):
        for c in range(0, depth.shape[1], stride):
            d = depth[r, c]
            if np.isfinite(d) and d > 0.0 and d <= max_depth and (not use_valid or valid[r, c]):
                n += 1
    return n


def _fill(depth, stride, max_depth, valid, use_valid, cx, cy, fx, fy, T, pts, idx):  # noqa: PLR0917  # pragma: no cover
    """Writes the points and flat pixel indices of the pixels :func:`_count` counts, in row-major order.

    float32 throughout, each coordinate as ``z * (T[k, 0] a + T[k, 1] b + T[k, 2]) + T[k, 3]``: the same
    operations in the same order as the numpy expression this replaces, so the same bits."""
    w = depth.shape[1]
    i = 0
    for r in range(0, depth.shape[0], stride):
        b = (np.float32(r) - cy) / fy
        for c in range(0, w, stride):
            d = depth[r, c]
            if np.isfinite(d) and d > 0.0 and d <= max_depth and (not use_valid or valid[r, c]):
                z = np.float32(d)
                a = (np.float32(c) - cx) / fx
                for k in range(3):
                    pts[i, k] = z * (T[k, 0] * a + T[k, 1] * b + T[k, 2]) + T[k, 3]
                idx[i] = r * w + c
                i += 1


_count = numba.njit(cache=True, nogil=True)(_count)
_fill = numba.njit(cache=True, nogil=True)(_fill)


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
    indices (N,) into the (H, W) image), in row-major pixel order.
    """
    depth = np.asarray(depth)
    if depth.dtype not in (np.float32, np.float64):
        depth = depth.astype(np.float64)
    if valid is None:
        mask, use_valid = np.ones((1, 1), np.bool_), False
    else:
        mask, use_valid = np.asarray(valid, dtype=np.bool_), True
        if mask.shape != depth.shape:
            raise ValueError(f"valid has shape {mask.shape}, depth {depth.shape}")
    stride = int(stride)
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}")
    # the bound in the depth's own precision, as numpy compares an array with a Python float
    bound = depth.dtype.type(max_depth)
    n = _count(depth, stride, bound, mask, use_valid)
    pts = np.empty((n, 3), np.float32)
    idx = np.empty(n, np.intp)
    k = intrinsics
    T = np.ascontiguousarray(T_odom_cam, dtype=np.float32)
    f32 = np.float32
    _fill(depth, stride, bound, mask, use_valid, f32(k.cx), f32(k.cy), f32(k.fx), f32(k.fy), T, pts, idx)
    return pts, idx
