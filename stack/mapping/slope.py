"""The slope term of the costmap: the terrain's inclination from the ground-height layer (the cloth surface
under each cell), lethal beyond the robot's ``max_slope_deg`` and costing in proportion below it."""

from __future__ import annotations

import numpy as np

from stack.core.messages import LETHAL, UNKNOWN


def slope_deg(ground_height: np.ndarray, resolution: float) -> np.ndarray:
    """(ny, nx) inclination (degrees) of the ground surface ``ground_height`` (ny, nx) m (NaN unknown),
    from its central-difference gradient (one-sided at the edges); NaN where the cell or a neighbour the
    gradient needs is unknown."""
    g = np.asarray(ground_height, dtype=np.float64)
    if min(g.shape) < 2:
        return np.full(g.shape, np.nan)
    dy, dx = np.gradient(g, resolution)
    out = np.degrees(np.arctan(np.hypot(dx, dy)))
    out[np.isnan(g)] = np.nan
    return out


def slope_costs(slope: np.ndarray, max_slope_deg: float, max_cost: int) -> np.ndarray:
    """(ny, nx) uint8 costs of ``slope`` (degrees, NaN unknown): lethal (254) steeper than
    ``max_slope_deg``, ``round(max_cost * slope / max_slope_deg)`` up to it, 0 where unknown."""
    s = np.asarray(slope, dtype=np.float64)
    known = np.isfinite(s)
    ratio = np.where(known, s, 0.0) / max_slope_deg
    out = np.rint(max_cost * np.clip(ratio, 0.0, 1.0)).astype(np.uint8)
    out[known & (s > max_slope_deg)] = LETHAL
    return out


def with_slope_costs(raw: np.ndarray, slope_cost: np.ndarray) -> np.ndarray:
    """The raw costmap ``raw`` (ny, nx) uint8 raised to ``slope_cost`` where it is known (unknown cells stay
    unknown: no point was seen there)."""
    return np.where(raw == UNKNOWN, raw, np.maximum(raw, slope_cost)).astype(np.uint8)


def with_steep_as_obstacles(heights: np.ndarray, steep: np.ndarray, lethal_height: float) -> np.ndarray:
    """A copy of the obstacle-height layer ``heights`` (ny, nx) m with the known cells marked ``steep``
    (ny, nx) bool raised to ``lethal_height`` (m), so a layer that keeps only heights (the global map) keeps
    them lethal."""
    out = np.array(heights, dtype=np.float32, copy=True)
    raise_ = steep & np.isfinite(out) & ~(out >= lethal_height)
    out[raise_] = lethal_height
    return out
