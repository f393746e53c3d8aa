"""Costmap levels and Nav2 inflation values."""

from __future__ import annotations

import math

import numpy as np
import pydantic
import pytest

from stack.core import RobotModel
from stack.mapping import CostmapConfig, finalize_unknown, inflate, inflation_cost, obstacle_costs


def test_single_threshold_is_binary_and_unknown_is_255() -> None:
    h = np.array([[np.nan, -0.4, 0.0, 0.29, 0.30, 2.0]], dtype=np.float32)
    assert obstacle_costs(h, [0.30]).tolist() == [[255, 0, 0, 0, 254, 254]]


def test_several_thresholds_give_graded_levels() -> None:
    h = np.array([0.05, 0.1, 0.15, 0.2, 0.29, 0.3, np.nan])
    assert obstacle_costs(h, [0.1, 0.2, 0.3]).tolist() == [0, 84, 84, 168, 168, 254, 255]
    assert obstacle_costs(h, [0.1, 0.3]).tolist() == [0, 126, 126, 126, 126, 254, 255]


def test_config_validation() -> None:
    with pytest.raises(pydantic.ValidationError):
        CostmapConfig(thresholds=[0.3, 0.2])
    with pytest.raises(pydantic.ValidationError):
        CostmapConfig(thresholds=[])
    with pytest.raises(pydantic.ValidationError):
        CostmapConfig(inflation_radius=-1.0)
    with pytest.raises(pydantic.ValidationError):
        CostmapConfig(unknown_field=1)


def _nav2_cost(d: float, inscribed: float, radius: float, factor: float) -> int:
    """Nav2 InflationLayer::computeCost, written out."""
    if d == 0:
        return 254
    if d > radius + 1e-9:
        return 0
    if d <= inscribed + 1e-9:
        return 253
    return int(252 * math.exp(-factor * (d - inscribed)))


def test_inflation_values_at_known_distances() -> None:
    cfg = CostmapConfig(inflation_radius=1.5, cost_scaling_factor=3.0)
    costs = np.zeros((41, 41), np.uint8)
    costs[20, 20] = 254
    out = inflate(costs, 0.1, cfg, 0.6)
    expect = {  # (di, dj) -> cost
        (0, 0): 254,
        (0, 1): 253,
        (3, 4): 253,  # 0.5 m
        (0, 6): 253,  # exactly the inscribed radius
        (0, 7): int(252 * math.exp(-3.0 * 0.1)),  # 186
        (6, 8): int(252 * math.exp(-3.0 * 0.4)),  # 1.0 m -> 75
        (9, 12): int(252 * math.exp(-3.0 * 0.9)),  # exactly the inflation radius -> 16
        (0, 16): 0,
        (20, 20): 0,
    }
    for (di, dj), value in expect.items():
        assert out[20 + di, 20 + dj] == value, (di, dj)
        assert out[20 - dj, 20 - di] == value, (di, dj)
    assert inflation_cost(np.array([0.0, 0.5, 0.7, 1.0, 1.6]), cfg, 0.6).tolist() == [254, 253, 186, 75, 0]


def test_default_inflation_is_the_inscribed_radius_only() -> None:
    cfg = CostmapConfig()
    costs = np.zeros((31, 31), np.uint8)
    costs[15, 15] = 254
    out = inflate(costs, 0.15, cfg, RobotModel().inscribed_radius)
    d = np.hypot(*np.meshgrid(np.arange(31) - 15, np.arange(31) - 15)) * 0.15
    assert set(np.unique(out).tolist()) == {0, 253, 254}
    np.testing.assert_array_equal(out == 253, (d > 0) & (d <= 0.6 + 1e-9))


@pytest.mark.parametrize("seed", range(4))
def test_inflation_matches_brute_force_nav2(seed: int) -> None:
    rng = np.random.default_rng(seed)
    cfg = CostmapConfig(inflation_radius=1.2, cost_scaling_factor=float(rng.uniform(0.5, 8.0)))
    res = 0.15
    costs = rng.choice(
        np.array([0, 0, 0, 0, 100, 254, 255], np.uint8),
        size=(40, 30),
        p=[0.5, 0.1, 0.1, 0.1, 0.05, 0.03, 0.12],
    )
    out = inflate(costs, res, cfg, 0.6)
    lethal = np.argwhere(costs == 254)
    ii, jj = np.indices(costs.shape)
    dist = np.min(np.hypot(ii[..., None] - lethal[:, 0], jj[..., None] - lethal[:, 1]), axis=-1) * res
    for (i, j), d in np.ndenumerate(dist):
        c = _nav2_cost(float(d), 0.6, 1.2, cfg.cost_scaling_factor)
        old = costs[i, j]
        expect = (c if c >= 253 else old) if old == 255 else max(old, c)
        assert out[i, j] == expect, (i, j, d, old)


def test_unknown_cells_and_inflate_unknown() -> None:
    costs = np.full((1, 12), 255, np.uint8)
    costs[0, 0] = 254
    cfg = CostmapConfig(inflation_radius=1.0, cost_scaling_factor=2.0)
    out = inflate(costs, 0.1, cfg, 0.3)
    assert out[0].tolist() == [254, 253, 253, 253] + [255] * 8
    out = inflate(costs, 0.1, cfg.model_copy(update={"inflate_unknown": True}), 0.3)
    assert out[0, :4].tolist() == [254, 253, 253, 253]
    assert out[0, 4] == int(252 * math.exp(-2.0 * 0.1)) and out[0, 10] == int(252 * math.exp(-2.0 * 0.7))
    assert out[0, 11] == 255
    assert finalize_unknown(out, 0)[0, 11] == 0


def test_no_lethal_cell_leaves_the_map_unchanged() -> None:
    costs = np.array([[0, 126, 255]], np.uint8)
    np.testing.assert_array_equal(inflate(costs, 0.5, CostmapConfig(inflation_radius=3.0), 0.6), costs)
