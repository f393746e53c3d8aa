"""Plane geometry shared by the planners, the mission manager and the benchmark."""

from __future__ import annotations

import numpy as np

from stack.core.transforms import wrap_angle


def polyline_length(points: np.ndarray) -> float:
    """Length (m) of a polyline through the x, y columns of ``points`` (N, >= 2); 0 for fewer than two
    points."""
    p = np.asarray(points, dtype=float)
    if len(p) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1).sum())


def pose_spread(poses: np.ndarray) -> tuple[float, float]:
    """How far a robot got over ``poses`` (N, 3) x, y, yaw: the largest distance (m) and the largest
    absolute heading change (rad) of any pose from the first; the planners' no-progress tests read it."""
    p = np.asarray(poses, dtype=float)
    moved = float(np.max(np.hypot(p[:, 0] - p[0, 0], p[:, 1] - p[0, 1])))
    turned = float(np.max(np.abs(wrap_angle(p[:, 2] - p[0, 2]))))
    return moved, turned
