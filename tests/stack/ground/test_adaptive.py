"""The terrain-adaptive cloth and the footprint check: rolling and flat terrain with obstacles on it."""

from __future__ import annotations

import numpy as np
import pytest

from stack.core.transforms import Pose3D
from stack.ground import CSFConfig, cloth_simulation_filter
from stack.ground.adaptive import (
    FootprintArea,
    adapt_config,
    footprint_lethal_fraction,
    segment_ground,
    terrain_config,
)
from stack.ground.terrain import estimate_terrain
from tests.stack.ground.terrains import SIZE, surface, terrain_with_obstacles

LETHAL = 0.30  # the presets' costmap threshold, metres above the cloth
CELL = 0.15  # the sim-tuned map's cell


def sim_tuned(**changes) -> CSFConfig:
    """The sim-tuned preset's cloth (the flat-terrain values that stop the cloth on its first iteration)."""
    return CSFConfig(cloth_resolution=0.15, rigidness=6, time_step=0.3, class_threshold=0.05, **changes)


def worst_ground_cell(points: np.ndarray, obstacle: np.ndarray, height_above: np.ndarray) -> float:
    """The highest height above the cloth of a map cell holding only true ground points (metres)."""
    ij = np.floor(points[:, :2] / CELL).astype(np.int64)
    key = ij[:, 0] * 100_000 + ij[:, 1]
    mixed = np.isin(key, key[obstacle])
    return float(np.nanmax(height_above[~obstacle & ~mixed]))


def meets_targets(
    points: np.ndarray, obstacle: np.ndarray, height_above: np.ndarray, ground: np.ndarray
) -> bool:
    """No ground-only cell at or above the lethal height, >= 95 % of the obstacle points non-ground."""
    return worst_ground_cell(points, obstacle, height_above) < LETHAL and np.mean(~ground[obstacle]) >= 0.95


@pytest.fixture(scope="module")
def rolling():
    return terrain_with_obstacles(0.5)


@pytest.fixture(scope="module")
def flat():
    return terrain_with_obstacles(0.0)


def test_terrain_estimate_tells_flat_tilted_and_rolling_ground_apart(rolling, flat) -> None:
    rng = np.random.default_rng(1)
    xy = rng.uniform(0.0, SIZE, (12000, 2))
    tilted = np.column_stack([xy, np.tan(np.radians(8.0)) * xy[:, 0]])
    e_flat = estimate_terrain(flat[0])  # boxes and trunks stand on it: the low percentile ignores them
    e_tilt = estimate_terrain(tilted)
    e_roll = estimate_terrain(rolling[0])
    assert e_flat.slope_deg < 0.5 and e_flat.roughness < 0.02
    assert e_tilt.slope_deg == pytest.approx(8.0, abs=0.3) and e_tilt.roughness < 0.02
    assert e_roll.roughness > 0.15
    assert estimate_terrain(np.full((10, 3), np.nan)).cells == 0


def test_adaptive_cloth_on_rolling_terrain_keeps_the_hills_ground_and_the_obstacles_not(rolling) -> None:
    pts, obstacle = rolling
    stiff = cloth_simulation_filter(pts, sim_tuned())
    # the flat-terrain cloth hangs under the hills: the test's targets catch it
    assert worst_ground_cell(pts, obstacle, stiff.height_above_cloth) > 0.5
    assert not meets_targets(pts, obstacle, stiff.height_above_cloth, stiff.ground_mask)
    config, regime = adapt_config(sim_tuned(adaptive=True), estimate_terrain(pts))
    assert regime == "terrain" and config == terrain_config(sim_tuned(adaptive=True))
    out = cloth_simulation_filter(pts, config)
    assert worst_ground_cell(pts, obstacle, out.height_above_cloth) < LETHAL
    assert np.mean(~out.ground_mask[obstacle]) >= 0.95
    assert meets_targets(pts, obstacle, out.height_above_cloth, out.ground_mask)
    # labelling everything ground passes the ground half and must fail the obstacle half
    everything = np.ones(len(pts), dtype=bool)
    assert not meets_targets(pts, obstacle, np.zeros(len(pts), np.float32), everything)


def test_adaptive_cloth_on_flat_terrain_labels_as_the_sim_tuned_cloth(flat) -> None:
    pts, obstacle = flat
    base = cloth_simulation_filter(pts, sim_tuned())
    result, check = segment_ground(
        pts, sim_tuned(adaptive=True), cloth_simulation_filter, area=None, lethal_height=LETHAL
    )
    assert check.regime == "flat"
    assert np.mean(result.ground_mask == base.ground_mask) >= 0.99
    assert np.mean(~result.ground_mask[obstacle]) >= 0.95


def _area(x: float, y: float, z_ground: float, margin: float = 1.0) -> FootprintArea:
    """The default robot (1.9 x 1.2 m, base_link 0.46 m up) standing level at (x, y) on ground z_ground."""
    pose = Pose3D(x, y, z_ground + 0.46)
    return FootprintArea(pose.matrix(), 0.95 + margin, 0.6 + margin, 0.46, tolerance=LETHAL)


def test_footprint_check_flags_a_cloth_under_the_hill_the_robot_stands_on(rolling) -> None:
    pts, _ = rolling
    top = np.array([[SIZE / 2 + 3.5, SIZE / 2]])  # near a crest: the stiff cloth is far below it
    area = _area(*top[0], float(surface(top, 0.5)[0]))
    flagged, check = segment_ground(
        pts, sim_tuned(), cloth_simulation_filter, area=area, lethal_height=LETHAL
    )
    assert check.state == "flagged" and check.regime == "configured"
    assert check.lethal_fraction > 0.9 and check.points > 100 and "footprint" in check.reason
    recovered, check = segment_ground(
        pts, sim_tuned(footprint_check="recover"), cloth_simulation_filter, area=area, lethal_height=LETHAL
    )
    assert check.state == "recovered" and check.lethal_fraction < 0.05
    frac, _ = footprint_lethal_fraction(pts, recovered.height_above_cloth, area, LETHAL)
    assert frac == check.lethal_fraction
    assert not np.array_equal(recovered.ground_mask, flagged.ground_mask)


def test_footprint_check_passes_a_good_cloth_beside_a_wall_and_is_undecided_without_ground() -> None:
    rng = np.random.default_rng(2)
    xy = rng.uniform(0.0, 16.0, (6000, 2))
    ground = np.column_stack([xy, np.zeros(len(xy))])
    wall_y = rng.uniform(6.0, 10.0, 1500)  # a 1 m high wall 0.9 m from the robot's side
    wall = np.column_stack([np.full(1500, 8.0 + 1.5), wall_y, rng.uniform(0.0, 1.0, 1500)])
    pts = np.vstack([ground, wall])
    area = _area(8.0, 8.0, 0.0)
    _, check = segment_ground(pts, CSFConfig(), cloth_simulation_filter, area=area, lethal_height=LETHAL)
    # the wall's foot is at the wheels' level but not above the cloth: a neighbour never fails the check
    assert check.state == "ok" and check.lethal_fraction < 0.05 and check.points > 100
    high = _area(8.0, 8.0, 2.0)  # a pose 2 m above any point (e.g. a 2D odometry's z): nothing to check
    _, check = segment_ground(pts, CSFConfig(), cloth_simulation_filter, area=high, lethal_height=LETHAL)
    assert check.state == "undecided" and check.points == 0
    _, check = segment_ground(
        pts, CSFConfig(footprint_check="off"), cloth_simulation_filter, area=area, lethal_height=LETHAL
    )
    assert check.state == "off"


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_footprint_area_contains_equals_the_numpy_test(dtype) -> None:
    rng = np.random.default_rng(9)
    pts = (rng.uniform(-2.5, 2.5, (20000, 3)) + [10.0, -4.0, 0.2]).astype(dtype)
    pts[rng.random(len(pts)) < 0.02, 0] = np.nan
    area = FootprintArea(Pose3D(10.1, -3.9, 0.5, 0.02, -0.05, 0.7).matrix(), 1.1, 0.8, 0.45, tolerance=0.3)
    T = area.T_base
    reach = float(np.hypot(area.half_length, area.half_width))
    near = (np.abs(pts[:, 0] - T[0, 3]) <= reach) & (np.abs(pts[:, 1] - T[1, 3]) <= reach)
    local = (pts[near].astype(np.float64) - T[:3, 3]) @ T[:3, :3]
    ref = np.zeros(len(pts), bool)
    ref[near] = (
        (np.abs(local[:, 0]) <= area.half_length)
        & (np.abs(local[:, 1]) <= area.half_width)
        & (np.abs(local[:, 2] + area.base_height) <= area.tolerance)
    )
    got = area.contains(pts)
    assert ref.sum() > 100 and near.sum() > ref.sum()
    assert np.array_equal(got, ref)
