"""Cloth simulation filter (Zhang et al. 2016): ground points and a ground surface from a point cloud.

Follows the authors' implementation (the PyPI ``cloth-simulation-filter``): the cloud is turned upside
down and a cloth dropped on it from above; here the same is done without the inversion, with the cloth
rising from below the lowest point. The cloth covers the bounding box plus a two-particle margin, starts
0.05 m beyond the extreme point, each particle collides with the height of the point nearest to it, and a
point is ground when it lies within ``class_threshold`` of the bilinear cloth height.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.core.transforms import Pose2D, Pose3D
from stack.ground.cloth import ClothGrid, bilinear
from stack.ground.config import CSFConfig
from stack.ground.raster import fill_empty, nearest_point_heights
from stack.ground.simulation import free_fall, simulate
from stack.ground.smoothing import smooth_slopes

MARGIN = 2  # particles of cloth beyond the bounding box on each side (the reference's clothbuffer_d)
START_OFFSET = 0.05  # the cloth starts this far beyond the extreme point, metres (cloth_y_height)

Motion = np.ndarray | Pose2D | Pose3D


@dataclass(frozen=True)
class CSFResult:
    """Output of :func:`cloth_simulation_filter`, aligned with the input points.

    ``height_above_cloth`` (N,) float32: point z minus cloth z, metres, positive above the ground (NaN for
    non-finite input points); ``ground_mask`` (N,) bool; ``cloth``: the final cloth;
    ``iterations_run``: simulation iterations done (early stop included).
    """

    height_above_cloth: np.ndarray
    ground_mask: np.ndarray
    cloth: ClothGrid
    iterations_run: int


def cloth_simulation_filter(
    points: np.ndarray,
    config: CSFConfig | None = None,
    *,
    warm_start: ClothGrid | None = None,
    motion: Motion | None = None,
) -> CSFResult:
    """Classify ``points`` ((N, 3+) metres, z up; extra columns ignored) into ground and non-ground.

    ``warm_start``: the previous frame's cloth (used when ``config.warm_start``); ``motion``: transform
    taking the previous cloth's frame to the points' frame (4x4 / 3x3 matrix, ``Pose2D`` or ``Pose3D``),
    None when both are in the same frame (e.g. odom). Deterministic; non-finite points get NaN / False.
    """
    config = config or CSFConfig()
    pts = np.asarray(points)
    if pts.ndim != 2 or pts.shape[1] < 3:
        raise ValueError(f"points must be (N, 3), got shape {pts.shape}")
    if not np.issubdtype(pts.dtype, np.floating):
        pts = pts.astype(np.float64)
    n = len(pts)
    finite = np.isfinite(pts[:, :3]).all(axis=1)
    all_finite = bool(finite.all())
    xyz = pts[:, :3] if all_finite else pts[finite, :3]
    hac = np.full(n, np.nan, dtype=np.float32)
    ground = np.zeros(n, dtype=bool)
    if len(xyz) == 0:
        empty = ClothGrid(np.zeros((0, 0), np.float32), (0.0, 0.0), config.cloth_resolution)
        return CSFResult(hac, ground, empty, 0)

    res = config.cloth_resolution
    x, y, z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    lo = xyz.min(axis=0)
    hi = xyz.max(axis=0)
    nx = int(np.floor((hi[0] - lo[0]) / res)) + 2 * MARGIN
    ny = int(np.floor((hi[1] - lo[1]) / res)) + 2 * MARGIN
    if nx * ny > config.max_particles:
        raise ValueError(
            f"the cloud's {hi[0] - lo[0]:.0f} x {hi[1] - lo[1]:.0f} m bounding box needs {nx * ny} particles "
            f"at {res} m (max_particles={config.max_particles}): crop the cloud first"
        )
    origin = (float(lo[0]) - MARGIN * res, float(lo[1]) - MARGIN * res)
    z0 = float(lo[2])
    u = (x - origin[0]) / res
    v = (y - origin[1]) / res
    zr = (z - z0).astype(np.float32)
    raw, _ = nearest_point_heights(u, v, zr, (ny, nx))
    terrain = fill_empty(raw)

    cold = np.float32(-START_OFFSET)
    if warm_start is not None and config.warm_start:
        start = _warm_heights(
            warm_start, motion, origin=origin, res=res, shape=(ny, nx), z0=z0, margin=config.warm_start_margin
        )
        heights, movable, iterations = simulate(terrain, start, start, config, config.iterations)
    else:
        h, old, done, stopped = free_fall(float(cold), float(terrain.min()), config)
        if stopped:
            heights = np.full((ny, nx), h, dtype=np.float32)
            movable = np.ones((ny, nx), dtype=bool)
            iterations = done
        else:
            heights, movable, run = simulate(
                terrain,
                np.full((ny, nx), h, np.float32),
                np.full((ny, nx), old, np.float32),
                config,
                config.iterations - done,
            )
            iterations = done + run
    if config.slope_smooth:
        smooth_slopes(heights, movable, terrain, config.slope_smooth_step)

    i0 = u.astype(np.intp)
    j0 = v.astype(np.intp)
    rel = zr - bilinear(heights, i0, j0, (u - i0).astype(np.float32), (v - j0).astype(np.float32))
    is_ground = np.abs(rel) < config.class_threshold
    if all_finite:
        hac = rel.astype(np.float32, copy=False)
        ground = is_ground
    else:
        hac[finite] = rel
        ground[finite] = is_ground
    cloth = ClothGrid((heights + np.float32(z0)).astype(np.float32), origin, res, movable)
    return CSFResult(hac, ground, cloth, iterations)


def _warm_heights(
    previous: ClothGrid,
    motion: Motion | None,
    *,
    origin: tuple[float, float],
    res: float,
    shape: tuple[int, int],
    z0: float,
    margin: float,
) -> np.ndarray:
    """Start heights (relative to z0): ``margin`` below the previous cloth, never below a cold start."""
    ny, nx = shape
    gx, gy = np.meshgrid(origin[0] + res * np.arange(nx), origin[1] + res * np.arange(ny))
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    dz = 0.0
    if motion is not None:
        T = motion.matrix() if isinstance(motion, Pose2D | Pose3D) else np.asarray(motion, dtype=np.float64)
        if T.shape == (4, 4):
            dz = float(T[2, 3])
            T = T[np.ix_([0, 1, 3], [0, 1, 3])]
        if T.shape != (3, 3):
            raise ValueError(f"motion must be a 3x3 or 4x4 transform, got shape {T.shape}")
        Tinv = np.linalg.inv(T)
        xy = xy @ Tinv[:2, :2].T + Tinv[:2, 2]
    prev = previous.height_at(xy).reshape(ny, nx).astype(np.float64) + dz - z0 - margin
    start = np.where(np.isnan(prev), -START_OFFSET, np.maximum(prev, -START_OFFSET))
    return start.astype(np.float32)
