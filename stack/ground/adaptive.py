"""The terrain-adaptive ground filter and its sanity check on the ground under the robot.

A cloth tuned for flat ground (stiff, a small time step) stays a flat sheet under the lowest point of the
cloud: on rolling terrain or a slope the hills stand above it and the whole map turns lethal. A soft cloth
with slope smoothing follows such terrain but, on flat ground, also rises into rocks and low obstacles.
:func:`adapt_config` picks between the two for each cloud from :func:`~stack.ground.terrain.estimate_terrain`.

Whatever the cloth, the robot stands on ground: when the points at the level of its wheels on its footprint
(plus a margin) are mostly lethal, the filter has failed there. :func:`segment_ground` flags that and, with
``footprint_check: recover``, re-segments the cloud with the softest cloth and keeps the result that
passes the check.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numba
import numpy as np

from stack.ground.config import CSFConfig
from stack.ground.terrain import TerrainEstimate, estimate_terrain

Regime = Literal["configured", "flat", "terrain"]
CheckState = Literal["off", "ok", "undecided", "flagged", "recovered"]


def _near(points, cx, cy, reach, out):  # pragma: no cover - compiled
    """out[i] = |x - cx| <= reach and |y - cy| <= reach, in double (NaN: False)."""
    for i in range(points.shape[0]):
        out[i] = abs(np.float64(points[i, 0]) - cx) <= reach and abs(np.float64(points[i, 1]) - cy) <= reach


_near = numba.njit(cache=True, nogil=True)(_near)


@dataclass(frozen=True)
class FootprintArea:
    """The ground the robot stands on: its footprint rectangle grown by the check's margin
    (``half_length`` / ``half_width``, metres, margin included) about base_link, whose pose in the points'
    frame is ``T_base`` (4x4), between ``tolerance`` below and above the plane of the wheels'
    contact (``base_height`` under base_link). Points there are the ground the robot drives on, whatever
    the cloth says: a pose whose height is off (a 2D odometry) finds none there and leaves the check
    undecided instead of failing it."""

    T_base: np.ndarray
    half_length: float
    half_width: float
    base_height: float
    tolerance: float

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: which of ``points`` ((N, 3+) metres, the frame of ``T_base``) lie in the area."""
        T = np.asarray(self.T_base, dtype=np.float64)
        reach = float(np.hypot(self.half_length, self.half_width))  # a cheap square test first
        near = np.empty(len(points), np.bool_)
        _near(points, float(T[0, 3]), float(T[1, 3]), reach, near)
        idx = np.flatnonzero(near)
        local = (np.asarray(points[idx, :3], dtype=np.float64) - T[:3, 3]) @ T[:3, :3]
        level = local[:, 2] + self.base_height
        out = np.zeros(len(points), dtype=bool)
        out[idx] = (
            (np.abs(local[:, 0]) <= self.half_length)
            & (np.abs(local[:, 1]) <= self.half_width)
            & (np.abs(level) <= self.tolerance)
        )
        return out


@dataclass(frozen=True)
class GroundCheck:
    """What the adaptive filter chose and what the footprint check found for one cloud.

    ``regime``: ``configured`` (adaptation off), ``flat`` (the configured cloth) or ``terrain`` (the soft
    cloth); ``terrain``: the estimate it was chosen from (None when adaptation is off); ``state``: the
    check's verdict; ``lethal_fraction``: of the checked points, the share above the lethal height
    (after the recovery when there was one); ``points``: how many points were checked; ``reason``: why
    the check flagged or recovered, None otherwise.
    """

    regime: Regime
    terrain: TerrainEstimate | None
    state: CheckState
    lethal_fraction: float | None
    points: int
    reason: str | None = None

    def as_dict(self) -> dict[str, Any]:
        """Plain data for the stage status."""
        terrain = None
        if self.terrain is not None:
            terrain = {
                "slope_deg": round(self.terrain.slope_deg, 2),
                "roughness_m": round(self.terrain.roughness, 3),
            }
        return {
            "regime": self.regime,
            "terrain": terrain,
            "check": self.state,
            "lethal_fraction": None if self.lethal_fraction is None else round(self.lethal_fraction, 3),
            "checked_points": self.points,
            "reason": self.reason,
        }


def terrain_config(config: CSFConfig) -> CSFConfig:
    """The soft cloth ``config`` switches to on terrain that is not flat."""
    return config.model_copy(
        update={
            "rigidness": min(config.rigidness, config.adaptive_rigidness),
            "time_step": max(config.time_step, config.adaptive_time_step),
            "slope_smooth": True,
            "slope_smooth_step": config.adaptive_slope_smooth_step,
        }
    )


def recovery_config(config: CSFConfig) -> CSFConfig:
    """The softest cloth, for a cloud whose labels failed the footprint check: the terrain cloth with the
    larger of the two slope-smoothing steps (the configured one is the reference's 0.3 m by default), which
    pins more of the cloth onto the measured terrain."""
    step = max(config.slope_smooth_step, config.adaptive_slope_smooth_step)
    return terrain_config(config).model_copy(update={"slope_smooth_step": step})


def adapt_config(config: CSFConfig, terrain: TerrainEstimate) -> tuple[CSFConfig, Regime]:
    """The cloth for terrain like ``terrain``: ``config`` itself on flat ground, else
    :func:`terrain_config`."""
    flat = terrain.roughness <= config.adaptive_flat_roughness and (
        terrain.slope_deg <= config.adaptive_flat_slope_deg
    )
    return (config, "flat") if flat else (terrain_config(config), "terrain")


def footprint_lethal_fraction(
    points: np.ndarray, height_above: np.ndarray, area: FootprintArea, lethal_height: float
) -> tuple[float | None, int]:
    """(share of the points inside ``area`` standing ``lethal_height`` or more above the cloth, their
    count); the share is None when no point is inside. ``points`` (N, 3+), ``height_above`` (N,) metres."""
    inside = area.contains(points) & np.isfinite(height_above)
    n = int(inside.sum())
    if n == 0:
        return None, 0
    return float(np.mean(height_above[inside] >= lethal_height)), n


def segment_ground(
    points: np.ndarray,
    config: CSFConfig,
    ground_filter: Callable[..., Any],
    *,
    area: FootprintArea | None,
    lethal_height: float,
    warm_start: Any = None,
) -> tuple[Any, GroundCheck]:
    """Segment ``points`` ((N, 3) metres, z up) with ``ground_filter`` (the contract of
    :func:`stack.ground.cloth_simulation_filter`) on the cloth ``config`` asks for, then check the ground
    in ``area`` (None: the check is off). Returns (the filter's result, what was chosen and found)."""
    terrain = None
    regime: Regime = "configured"
    used = config
    if config.adaptive:
        terrain = estimate_terrain(points)
        used, regime = adapt_config(config, terrain)
    result = ground_filter(points, used, warm_start=warm_start)
    if area is None or config.footprint_check == "off":
        return result, GroundCheck(regime, terrain, "off", None, 0)
    hac = np.asarray(result.height_above_cloth)
    fraction, n = footprint_lethal_fraction(points, hac, area, lethal_height)
    if n < config.footprint_min_points or fraction is None:
        return result, GroundCheck(regime, terrain, "undecided", fraction, n)
    limit = config.footprint_max_obstacle_fraction
    if fraction <= limit:
        return result, GroundCheck(regime, terrain, "ok", fraction, n)
    reason = (
        f"ground filter marks {fraction:.0%} of the {n} ground points on and around the footprint as "
        f"obstacles "
        f"(rigidness {used.rigidness}, time_step {used.time_step:g}, slope_smooth {used.slope_smooth})"
    )
    if config.footprint_check == "flag":
        return result, GroundCheck(regime, terrain, "flagged", fraction, n, reason)
    soft = recovery_config(config)
    retry = ground_filter(points, soft, warm_start=None)
    retry_fraction, _ = footprint_lethal_fraction(
        points, np.asarray(retry.height_above_cloth), area, lethal_height
    )
    if retry_fraction is not None and retry_fraction <= limit:
        why = f"{reason}; re-segmented with rigidness {soft.rigidness}: {retry_fraction:.0%}"
        return retry, GroundCheck(regime, terrain, "recovered", retry_fraction, n, why)
    why = f"{reason}; a softer cloth did not help ({retry_fraction:.0%})"
    if retry_fraction is not None and retry_fraction < fraction:
        return retry, GroundCheck(regime, terrain, "flagged", retry_fraction, n, why)
    return result, GroundCheck(regime, terrain, "flagged", fraction, n, why)
