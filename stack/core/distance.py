"""Exact Euclidean distance transform: OpenCV's speed, scipy's values, the same result on every call.

OpenCV's exact transform (``DIST_MASK_PRECISE``) returns float32 square roots that differ by an ulp from
call to call on identical input (seen on 37 x 37 TEB windows: 1.9e-6 cells at 16 cells, in about 4 % of the
calls), which made closed-loop runs irreproducible. The squared distances it finds are exact integers, so
rounding the square and taking a float64 square root recovers exactly what ``scipy.ndimage
.distance_transform_edt`` computes, about 3x faster than scipy.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from scipy import ndimage

#: Tolerance (m) of distance-to-radius comparisons on the cell lattice: a cell centre exactly on a radius
#: (up to float rounding of ``cells * resolution``) is within it. Shared by the mapping's inflation and the
#: planner's relaxed costmaps, so both draw the same inscribed disc.
RADIUS_EPS = 1e-9

#: Largest grid diagonal (cells) for the rounding: a float32 distance d carries a relative error of a few
#: 2^-24, so d^2 is off by about 2.4e-7 d^2, which stays under half a unit up to d ~ 1400 cells. Larger
#: grids (whose distances could exceed that) fall back to scipy.
_MAX_EXACT_DIAGONAL = 1000.0


def exact_distance_cells(free: np.ndarray) -> np.ndarray:
    """Distance (float64 cells) from every cell to the nearest ``False`` cell of the 2D bool ``free``;
    bitwise equal to ``scipy.ndimage.distance_transform_edt(free)`` and deterministic."""
    free = np.asarray(free, dtype=bool)
    if free.ndim != 2:
        raise ValueError(f"free must be a 2D grid, got shape {free.shape}")
    if free.all() or math.hypot(*free.shape) > _MAX_EXACT_DIAGONAL:
        return ndimage.distance_transform_edt(free)
    d = cv2.distanceTransform(free.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    squared = np.square(d, dtype=np.float64)
    np.rint(squared, out=squared)
    return np.sqrt(squared, out=squared)
