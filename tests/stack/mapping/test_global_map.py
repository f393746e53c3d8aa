"""GlobalHeightMap merge rules."""

from __future__ import annotations

import numpy as np
import pytest

from stack.mapping import (
    CostmapConfig,
    ElevationMap,
    ElevationMapConfig,
    GlobalHeightMap,
    inflate,
    obstacle_costs,
)


def _scan(emap: ElevationMap, xy: list[tuple[float, float]], h: list[float], t: float) -> None:
    emap.update(np.array(xy), np.array(h), np.zeros(len(h)), t)


def test_overwrite_keeps_out_of_view_lethal_and_clears_reobserved_free() -> None:
    emap = ElevationMap(ElevationMapConfig(length=10.0, resolution=0.5))
    gmap = GlobalHeightMap(0.5, 40.0)
    assert gmap.n == 80 and gmap.origin == (-20.0, -20.0)
    _scan(emap, [(3.0, 0.0), (-3.0, 1.0)], [1.0, 0.8], 0.0)
    gmap.merge(emap.layer("obstacle_height"), emap.window_index)
    emap.move_to(12.0, 0.0)  # both obstacles leave the local window
    _scan(emap, [(12.0, 2.0)], [0.1], 1.0)
    gmap.merge(emap.layer("obstacle_height"), emap.window_index)
    i, j = 40, 46  # (3.0, 0.0)
    assert gmap.heights[i, j] == 1.0 and gmap.heights[42, 34] == np.float32(0.8)
    assert gmap.heights[44, 64] == np.float32(0.1)
    emap.move_to(0.0, 0.0)
    _scan(emap, [(3.1, 0.1)], [0.0], 2.0)
    gmap.merge(emap.layer("obstacle_height"), emap.window_index)
    assert gmap.heights[i, j] == 0.0  # re-observed free: cleared
    assert gmap.heights[42, 34] == np.float32(0.8)  # never re-observed: persists
    assert np.count_nonzero(~np.isnan(gmap.heights)) == 3


def test_max_merge_keeps_the_highest_obstacle() -> None:
    gmap = GlobalHeightMap(1.0, 10.0)
    local = np.full((4, 4), np.nan, np.float32)
    local[1, 1] = 2.0
    gmap.merge(local, (0, 0), "max")
    local[1, 1] = 0.1
    local[2, 2] = 0.5
    gmap.merge(local, (0, 0), "max")
    assert gmap.heights[6, 6] == 2.0 and gmap.heights[7, 7] == 0.5
    gmap.merge(local, (0, 0), "overwrite")
    assert gmap.heights[6, 6] == np.float32(0.1)


def test_local_window_partly_outside_is_clipped() -> None:
    gmap = GlobalHeightMap(1.0, 10.0)  # absolute cells -5 .. 4
    local = np.arange(36, dtype=np.float32).reshape(6, 6)
    gmap.merge(local, (2, -8))  # x cells 2..7, y cells -8..-3
    known = ~np.isnan(gmap.heights)
    assert known.sum() == 3 * 3
    assert gmap.heights[0, 7] == local[3, 0] and gmap.heights[2, 9] == local[5, 2]
    gmap.merge(local, (50, 50))
    assert (~np.isnan(gmap.heights)).sum() == 9


@pytest.mark.parametrize("seed", range(3))
def test_incremental_inflation_equals_full_recompute(seed: int) -> None:
    rng = np.random.default_rng(seed)
    cfg = CostmapConfig(inflation_radius=1.5, cost_scaling_factor=2.0, thresholds=[0.2, 0.5])
    gmap = GlobalHeightMap(0.25, 20.0)  # 80 x 80 cells
    for step in range(6):
        local = rng.choice(
            np.array([np.nan, 0.0, 0.3, 1.0], np.float32), size=(16, 16), p=[0.3, 0.5, 0.1, 0.1]
        )
        gmap.merge(local, tuple(rng.integers(-44, 36, size=2)), "overwrite" if step % 2 else "max")
        got = gmap.inflated_costs(cfg, 0.6)
        expect = inflate(obstacle_costs(gmap.heights, cfg.thresholds), 0.25, cfg, 0.6)
        np.testing.assert_array_equal(got, expect)
    other = cfg.model_copy(update={"inflation_radius": 0.5})
    np.testing.assert_array_equal(
        gmap.inflated_costs(other, 0.6),
        inflate(obstacle_costs(gmap.heights, other.thresholds), 0.25, other, 0.6),
    )


def test_view_range_follows_the_height_it_came_with() -> None:
    gmap = GlobalHeightMap(1.0, 10.0)
    local = np.full((4, 4), np.nan, np.float32)
    rng = np.full((4, 4), np.nan, np.float32)
    local[1, 1], rng[1, 1] = 2.0, 9.0
    local[2, 2], rng[2, 2] = 0.5, 4.0
    gmap.merge(local, (0, 0), "max", rng)
    assert gmap.view_range[6, 6] == 9.0 and gmap.view_range[7, 7] == 4.0
    local[1, 1], rng[1, 1] = 0.1, 1.0  # lower: max keeps the height and the range it was seen from
    local[2, 2], rng[2, 2] = 0.9, 2.0  # higher: both replaced
    gmap.merge(local, (0, 0), "max", rng)
    assert gmap.view_range[6, 6] == 9.0 and gmap.view_range[7, 7] == 2.0
    gmap.merge(local, (0, 0), "overwrite")  # no ranges given (LiDAR): 0 wherever a height is stored
    assert gmap.view_range[6, 6] == 0.0 and gmap.view_range[7, 7] == 0.0
    assert np.isnan(gmap.view_range[5, 5]) and np.count_nonzero(~np.isnan(gmap.view_range)) == 2
