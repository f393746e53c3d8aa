"""Sensor noise models of a point cloud: a 3D covariance per point, almost all of it along the ray.

A range sensor's point ``p = s + r u`` (sensor ``s``, unit ray ``u``, range ``r``) with a range error of
sigma ``sigma_r`` has the covariance ``sigma_r^2 u u^T``. Split into what the elevation map needs:

- the height variance ``sigma_r^2 u_z^2`` (plus a floor ``height_sigma_min^2``: the ground filter's own
  error and the cell's extent, so that a level ray still has a finite height variance);
- the horizontal sigma along the ray's ground track, ``sigma_r |u_xy|``, which for a near-horizontal camera
  is almost the whole error: it is spread over cells, not put into the height (``stack.mapping.fusion``).

Range sigmas: a LiDAR's is small and nearly constant; a monocular depth's grows with the depth ``z``: a
rescaled inverse depth ``1/z`` with error sigma ``s`` (1/m) gives ``sigma_z = z^2 s`` to first order.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PointNoise:
    """Per-point noise of a cloud. ``height_var`` (N,) float32 m^2; ``horizontal_sigma`` (N,) float32 m,
    along ``ray_xy`` (N, 2) float32, the unit horizontal direction from the sensor to the point (any unit
    vector where the ray is vertical)."""

    height_var: np.ndarray
    horizontal_sigma: np.ndarray
    ray_xy: np.ndarray

    def take(self, index: np.ndarray) -> PointNoise:
        """The noise of the points at ``index`` (M,)."""
        return PointNoise(self.height_var[index], self.horizontal_sigma[index], self.ray_xy[index])


#: ``noise(index (M,)) -> PointNoise`` of the cloud's points at ``index``: the map asks only for the points
#: it keeps (one per cell), so the model is evaluated on those alone.
NoiseModel = Callable[[np.ndarray], "PointNoise"]


def lidar_range_sigma(n: int, sigma: float) -> np.ndarray:
    """(n,) float32: the constant range sigma ``sigma`` (m) of every LiDAR return."""
    return np.full(n, sigma, dtype=np.float32)


def mono_range_sigma(depth: np.ndarray, inverse_depth_sigma: float) -> np.ndarray:
    """(N,) float32 range sigma (m) of monocular points at z-depth ``depth`` (N,) m, from the frame's
    inverse-depth sigma (1/m): ``depth^2 * inverse_depth_sigma`` (first-order propagation of ``z = 1 / w``).
    The range and the z-depth of a pixel differ by the ray's angle to the optical axis, a factor near 1 that
    is left out."""
    z = np.asarray(depth, dtype=np.float32)
    return (z * z * np.float32(inverse_depth_sigma)).astype(np.float32, copy=False)


def optical_depth(points: np.ndarray, T_odom_cam: np.ndarray) -> np.ndarray:
    """(N,) float32 z-depth of odom ``points`` (N, 3) in the camera whose optical frame is ``T_odom_cam``
    (4, 4), metres."""
    T = np.asarray(T_odom_cam, dtype=np.float64)
    d = np.asarray(points, dtype=np.float64) - T[:3, 3]
    return (d @ T[:3, 2]).astype(np.float32)


def point_noise(
    points: np.ndarray, sensor: np.ndarray, range_sigma: np.ndarray, *, height_sigma_min: float
) -> PointNoise:
    """The :class:`PointNoise` of ``points`` (N, 3) odom seen from ``sensor`` (3,) odom with range sigmas
    ``range_sigma`` (N,) m (module docstring)."""
    p = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    s = np.asarray(sensor, dtype=np.float32).reshape(3)
    sr = np.asarray(range_sigma, dtype=np.float32).reshape(-1)
    d = p - s
    r = np.sqrt(np.einsum("ij,ij->i", d, d))
    safe = np.where(r > 1e-6, r, 1.0).astype(np.float32)
    uz = d[:, 2] / safe
    hxy = np.hypot(d[:, 0], d[:, 1])
    ray = np.where(hxy[:, None] > 1e-6, d[:, :2] / np.where(hxy > 1e-6, hxy, 1.0)[:, None], [1.0, 0.0])
    height_var = sr * sr * uz * uz + np.float32(height_sigma_min) ** 2
    horizontal = sr * hxy / safe
    return PointNoise(
        height_var=height_var.astype(np.float32),
        horizontal_sigma=horizontal.astype(np.float32),
        ray_xy=ray.astype(np.float32),
    )
