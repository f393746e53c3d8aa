"""Obstacle heights -> Nav2 costs (threshold levels) and Nav2-style inflation of lethal cells."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from stack.core.distance import RADIUS_EPS, exact_distance_cells
from stack.core.messages import FREE, INSCRIBED, LETHAL, UNKNOWN
from stack.mapping.config import CostmapConfig

_EPS = RADIUS_EPS


def level_costs(n_thresholds: int) -> np.ndarray:
    """Cost of each threshold level (uint8, length K): ``round(252 * k / K)`` for k < K, 254 for the last."""
    k = np.arange(1, n_thresholds + 1)
    costs = np.round(252.0 * k / n_thresholds).astype(np.uint8)
    costs[-1] = LETHAL
    return costs


def obstacle_costs(obstacle_height: np.ndarray, thresholds: list[float] | tuple[float, ...]) -> np.ndarray:
    """(ny, nx) obstacle heights (m, NaN unknown) -> (ny, nx) uint8 raw costs: 255 unknown, 0 below the first
    threshold, the graded level of the highest threshold reached, 254 at or above the last one."""
    h = np.asarray(obstacle_height)
    thr = np.asarray(thresholds, dtype=h.dtype if h.dtype.kind == "f" else np.float64)
    table = np.concatenate([[FREE], level_costs(len(thr)), [UNKNOWN]]).astype(np.uint8)
    # searchsorted(side="right") counts the thresholds <= h; NaN sorts after every threshold -> index K+1.
    level = np.searchsorted(thr, h, side="right")
    level[np.isnan(h)] = len(thr) + 1
    return table[level]


@lru_cache(maxsize=32)
def _inflation_lut(
    resolution: float, inscribed_radius: float, inflation_radius: float, cost_scaling_factor: float
) -> np.ndarray:
    """uint8 cost indexed by the squared distance in cells (exact: cell centres are on an integer lattice)."""
    max_sq = int(math.floor((inflation_radius / resolution) ** 2 + 1e-6))
    d = np.sqrt(np.arange(max_sq + 2, dtype=np.float64)) * resolution
    decay = (INSCRIBED - 1) * np.exp(-cost_scaling_factor * (d - inscribed_radius))
    lut = np.where(d <= inscribed_radius + _EPS, float(INSCRIBED), np.floor(decay + _EPS))
    lut[d > inflation_radius + _EPS] = FREE
    lut[0] = LETHAL
    lut[-1] = FREE  # every distance beyond the radius is clipped to this entry
    return lut.astype(np.uint8)


def inflation_radius(config: CostmapConfig, inscribed_radius: float) -> float:
    """The inflation radius in use (m): the configured one, or the robot's inscribed radius when unset."""
    return inscribed_radius if config.inflation_radius is None else config.inflation_radius


def inflation_cost(
    distance: float | np.ndarray, config: CostmapConfig, inscribed_radius: float
) -> np.ndarray:
    """Nav2's inflation cost at ``distance`` metres from the nearest lethal cell centre: 254 at 0, 253 within
    ``inscribed_radius`` (m, the robot's), ``int(252 * exp(-cost_scaling_factor * (d - inscribed_radius)))``
    up to the inflation radius, 0 beyond."""
    d = np.asarray(distance, dtype=np.float64)
    decay = np.floor((INSCRIBED - 1) * np.exp(-config.cost_scaling_factor * (d - inscribed_radius)) + _EPS)
    out = np.where(d <= inscribed_radius + _EPS, float(INSCRIBED), decay)
    out = np.where(d > inflation_radius(config, inscribed_radius) + _EPS, float(FREE), out)
    return np.where(d <= _EPS, float(LETHAL), out).astype(np.uint8)


def lethal_distance_cells(costs: np.ndarray) -> np.ndarray | None:
    """Exact Euclidean distance (cells, float64) from every cell centre to the nearest lethal cell centre, or
    None when there is no lethal cell."""
    not_lethal = costs != LETHAL
    if not_lethal.all():
        return None
    return exact_distance_cells(not_lethal)


def inflate(
    costs: np.ndarray, resolution: float, config: CostmapConfig, inscribed_radius: float
) -> np.ndarray:
    """Inflate the lethal cells of a raw uint8 costmap (Nav2 InflationLayer semantics); ``inscribed_radius``
    (m) is the robot's (``RobotModel.inscribed_radius``).

    Each cell takes max(own cost, inflation cost); an unknown (255) cell is overwritten only by a cost of 253
    or more, or by any cost > 0 when ``inflate_unknown``. Graded (non-lethal) cells are not inflated.
    """
    costs = np.asarray(costs, dtype=np.uint8)
    radius = inflation_radius(config, inscribed_radius)
    if radius <= 0.0:
        return costs.copy()
    dist = lethal_distance_cells(costs)
    if dist is None:
        return costs.copy()
    lut = _inflation_lut(float(resolution), inscribed_radius, radius, config.cost_scaling_factor)
    sq = np.rint(np.square(dist, dtype=np.float32))
    np.minimum(sq, len(lut) - 1, out=sq)
    inflated = lut[sq.astype(np.intp)]
    out = np.maximum(costs, inflated)
    unknown = costs == UNKNOWN
    if unknown.any():
        floor_cost = 1 if config.inflate_unknown else INSCRIBED
        take = unknown & (inflated >= floor_cost)
        out[take] = inflated[take]
    return out


def finalize_unknown(costs: np.ndarray, unknown_cost: int) -> np.ndarray:
    """Write ``unknown_cost`` into the cells still unknown (in place when it differs from 255)."""
    if unknown_cost != UNKNOWN:
        costs[costs == UNKNOWN] = unknown_cost
    return costs
