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
from stack.ground import pointops
from stack.ground.cloth import ClothGrid
from stack.ground.config import DOUBLE_MOVE, SINGLE_MOVE, CSFConfig
from stack.ground.free_fall import DAMPING, free_fall
from stack.ground.slope_smoothing import smooth_slopes
from stack.ground.sweep import relax_cloth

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
    res = config.cloth_resolution
    finite, count, lo, hi = pointops.bounds(pts)
    if count == 0:
        empty = ClothGrid(np.zeros((0, 0), np.float32), (0.0, 0.0), res)
        return CSFResult(np.full(n, np.nan, np.float32), np.zeros(n, bool), empty, 0)

    nx = int(np.floor((hi[0] - lo[0]) / res)) + 2 * MARGIN
    ny = int(np.floor((hi[1] - lo[1]) / res)) + 2 * MARGIN
    if nx * ny > config.max_particles:
        raise ValueError(
            f"the cloud's {hi[0] - lo[0]:.0f} x {hi[1] - lo[1]:.0f} m bounding box needs {nx * ny} particles "
            f"at {res} m (max_particles={config.max_particles}): crop the cloud first"
        )
    origin = (float(lo[0]) - MARGIN * res, float(lo[1]) - MARGIN * res)
    # Heights are absolute, in float64: the reference's arithmetic.
    z0 = 0.0
    terrain = pointops.fill(pointops.raster(pts, finite, origin, res, (ny, nx)))

    cold = float(lo[2]) - z0 - START_OFFSET
    if warm_start is not None and config.warm_start:
        begin = _warm_heights(
            warm_start, motion, origin=origin, res=res, shape=(ny, nx), z0=z0, margin=config.warm_start_margin
        )
        begin = np.maximum(begin, cold)
        heights, movable, iterations = _simulate(terrain, begin, begin, config, config.iterations)
    else:
        h, old, done, stopped = free_fall(cold, float(terrain.min()), config)
        if stopped:
            heights = np.full((ny, nx), h, dtype=np.float64)
            movable = np.ones((ny, nx), dtype=bool)
            iterations = done
        else:
            full = np.full((ny, nx), h, dtype=np.float64)
            prev = np.full((ny, nx), old, dtype=np.float64)
            heights, movable, run = _simulate(terrain, full, prev, config, config.iterations - done)
            iterations = done + run
    if config.slope_smooth:
        smooth_slopes(heights, movable, terrain, config.slope_smooth_step)

    hac, ground = pointops.classify(pts, finite, heights, origin, res, config.class_threshold)
    cloth = ClothGrid((heights + z0).astype(np.float32), origin, res, movable)
    return CSFResult(hac, ground, cloth, iterations)


def _simulate(
    terrain: np.ndarray, start: np.ndarray, previous: np.ndarray, config: CSFConfig, budget: int
) -> tuple[np.ndarray, np.ndarray, int]:
    return relax_cloth(
        terrain,
        start,
        previous,
        double=DOUBLE_MOVE[config.rigidness],
        single=SINGLE_MOVE[config.rigidness],
        disp=config.gravity_displacement,
        keep=1.0 - DAMPING,
        stop=config.stop_threshold,
        max_iterations=budget,
    )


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
    """Start heights relative to z0, ``margin`` below the previous cloth; -inf where it has none."""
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
    return np.where(np.isnan(prev), -np.inf, prev)
