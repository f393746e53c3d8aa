"""The costmap's slope term: the inclination of a synthetic ramp, its costs (lethal beyond the robot's
limit, in proportion below it) and the mapping pipeline on a ramp with the term on and off."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from stack.core.messages import LETHAL, UNKNOWN, PointCloud
from stack.core.robot import RobotModel
from stack.core.transforms import Pose3D
from stack.mapping import CostmapConfig, ElevationMapConfig, MappingPipeline, slope_costs, slope_deg

MAX_SLOPE = RobotModel().max_slope_deg  # 30 deg


def ramp(angle_deg: float, n: int = 20, res: float = 0.5) -> np.ndarray:
    """(n, n) ground heights rising along x at ``angle_deg``."""
    x = np.arange(n) * res
    return np.tile(x * math.tan(math.radians(angle_deg)), (n, 1))


@pytest.mark.parametrize("angle", [0.0, 10.0, 25.0, 40.0])
def test_the_slope_of_a_ramp_is_its_angle(angle: float) -> None:
    s = slope_deg(ramp(angle), 0.5)
    assert np.allclose(s, angle, atol=1e-6)
    tilted = np.rot90(ramp(angle))  # rising along y: same angle
    assert np.allclose(slope_deg(tilted, 0.5), angle, atol=1e-6)


def test_steeper_than_the_limit_is_lethal_gentler_costs_in_proportion_unknown_is_free() -> None:
    costs = slope_costs(np.array([[0.0, 15.0, 29.9, 30.5, 45.0, np.nan]]), MAX_SLOPE, 200)
    assert costs.tolist() == [[0, 100, 199, LETHAL, LETHAL, 0]]
    g = ramp(20.0)
    g[5, 5] = np.nan  # an unseen cell: its neighbours' gradient is unknown, not steep
    s = slope_deg(g, 0.5)
    assert np.isnan(s[5, 5]) and np.isnan(s[4, 5]) and np.isnan(s[5, 4])
    assert not (slope_costs(s, MAX_SLOPE, 200) == LETHAL).any()


@dataclass
class _Result:
    height_above_cloth: np.ndarray
    ground_mask: np.ndarray
    cloth: object


def _all_ground(points: np.ndarray, config: object, *, warm_start: object = None) -> _Result:
    """A ground filter whose cloth follows the points exactly (every point ground)."""
    return _Result(np.zeros(len(points), dtype=np.float32), np.ones(len(points), dtype=bool), None)


def _two_ramps() -> np.ndarray:
    """Ground points on 16 m x 16 m around the origin: flat for x < 2, rising at 15 deg on 2 <= x < 5 and at
    45 deg from x = 5 on (a wall of terrain no obstacle threshold sees as such: every point is ground)."""
    g = np.arange(-8.0, 8.0, 0.1)
    gx, gy = np.meshgrid(g, g)
    z = np.where(gx < 2.0, 0.0, (np.minimum(gx, 5.0) - 2.0) * math.tan(math.radians(15.0)))
    z = z + np.where(gx >= 5.0, (gx - 5.0) * math.tan(math.radians(45.0)), 0.0)
    return np.stack([gx.ravel(), gy.ravel(), z.ravel()], axis=1).astype(np.float32)


def _costs_at(out, x: float) -> np.ndarray:  # noqa: ANN001
    local = out.local
    j = int((x - local.origin[0]) / local.resolution)
    return local.data[10:-10, j]


@pytest.mark.parametrize("slope_cost", [False, True])
def test_the_pipeline_marks_the_steep_ramp_lethal_only_with_the_slope_term(slope_cost: bool) -> None:
    costmap = CostmapConfig(slope_cost=slope_cost)
    elevation = ElevationMapConfig(length=16.0, resolution=0.5)
    pipe = MappingPipeline(elevation, costmap, None, ground_filter=_all_ground)
    out = pipe.update(PointCloud(t=0.0, frame="odom", points=_two_ramps()), Pose3D())
    flat, gentle, steep = _costs_at(out, -2.0), _costs_at(out, 3.5), _costs_at(out, 6.5)
    assert (flat == 0).all() and not (out.local.data == UNKNOWN).all()
    if not slope_cost:  # today's map: ground is ground, however steep
        assert (gentle == 0).all() and (steep == 0).all()
        return
    assert (steep == LETHAL).all()
    expected = round(200 * 15.0 / MAX_SLOPE)
    assert np.all(np.abs(gentle.astype(int) - expected) <= 2)
    g = out.global_
    jg = int((6.5 - g.origin[0]) / g.resolution)
    ig = int((0.0 - g.origin[1]) / g.resolution)
    assert g.data[ig, jg] == LETHAL  # the global map keeps the steep ramp lethal too
