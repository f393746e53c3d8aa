"""Plane geometry shared by the planners, the mission manager and the benchmark."""

from __future__ import annotations

import numpy as np


def polyline_length(points: np.ndarray) -> float:
    """Length (m) of a polyline through the x, y columns of ``points`` (N, >= 2); 0 for fewer than two
    points."""
    p = np.asarray(points, dtype=float)
    if len(p) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1).sum())
