"""The terrain a cloud shows, in two numbers: its slope and its roughness (for the adaptive cloth).

The cloud is binned into coarse cells; each cell's low height (a low percentile of its points' z, so a
tree trunk or a bush standing in the cell does not lift it) approximates the ground there. A plane fitted
to those heights with outlier rejection (cells under a rock or a wall) gives the slope; the robust spread
of the cells' heights about the plane (1.4826 x their median absolute deviation) is the roughness: near 0
on a flat or uniformly tilted floor, a good fraction of the amplitude on rolling hills.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAD_TO_SIGMA = 1.4826  # a normal distribution's sigma per unit of median absolute deviation
REJECT_SIGMAS = 3.0  # plane refits drop cells further than this many robust sigmas from the plane
MAX_POINTS = 10_000  # thinned by a stride beyond this: every cell of a 30 m map with points keeps some


@dataclass(frozen=True)
class TerrainEstimate:
    """``slope_deg``: tilt of the robust ground plane, degrees; ``roughness``: robust spread of the cells'
    low heights about that plane, metres; ``cells``: occupied coarse cells the estimate used (0: too few
    points, both numbers 0)."""

    slope_deg: float
    roughness: float
    cells: int


def estimate_terrain(
    points: np.ndarray, *, cell: float = 1.0, percentile: float = 10.0, min_points: int = 1
) -> TerrainEstimate:
    """Slope and roughness of the ground under ``points`` ((N, 3+) metres, z up; non-finite rows ignored).

    ``cell``: coarse cell side, metres; ``percentile``: the per-cell height taken as the ground's (0-100);
    cells with fewer than ``min_points`` points are left out. Fewer than 6 usable cells give a flat estimate.
    Clouds above ``MAX_POINTS`` are thinned by a regular stride first (a few milliseconds then).
    """
    pts = np.asarray(points)[:, :3]
    if len(pts) > MAX_POINTS:
        pts = pts[:: -(-len(pts) // MAX_POINTS)]
    pts = pts[np.isfinite(pts).all(axis=1)].astype(np.float64)
    if len(pts) == 0:
        return TerrainEstimate(0.0, 0.0, 0)
    ij = np.floor((pts[:, :2] - pts[:, :2].min(axis=0)) / cell).astype(np.int64)
    key = ij[:, 0] * (int(ij[:, 1].max()) + 1) + ij[:, 1]
    z = pts[:, 2]
    span = float(z.max() - z.min()) + 1.0
    order = np.argsort(key * span + (z - z.min()))  # by cell, then by height within it
    key, z = key[order], z[order]
    starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    counts = np.diff(np.r_[starts, len(key)])
    ok = counts >= min_points
    starts, counts = starts[ok], counts[ok]
    if len(starts) < 6:
        return TerrainEstimate(0.0, 0.0, int(len(starts)))
    low = z[starts + np.floor((counts - 1) * percentile / 100.0).astype(np.int64)]
    cx = pts[order, 0][starts]  # any point of the cell locates it well enough for a plane
    cy = pts[order, 1][starts]
    A = np.column_stack([cx - cx.mean(), cy - cy.mean(), np.ones_like(cx)])
    use = np.ones(len(low), dtype=bool)
    for _ in range(3):
        coef, *_ = np.linalg.lstsq(A[use], low[use], rcond=None)
        resid = low - A @ coef
        sigma = MAD_TO_SIGMA * float(np.median(np.abs(resid[use] - np.median(resid[use]))))
        keep = np.abs(resid - np.median(resid[use])) <= REJECT_SIGMAS * max(sigma, 0.02)
        if keep.sum() < 6 or np.array_equal(keep, use):
            break
        use = keep
    slope = float(np.degrees(np.arctan(np.hypot(coef[0], coef[1]))))
    return TerrainEstimate(slope, sigma, int(len(low)))
