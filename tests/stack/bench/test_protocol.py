"""Benchmark configurations: each names its preset, perception mode and local planner."""

from __future__ import annotations

from stack.bench import CONFIG_NAMES
from stack.bench.protocol import stack_config


def test_mppi_configuration_is_real_params_with_the_mppi_local_planner() -> None:
    assert "lidar-real-params-mppi" in CONFIG_NAMES
    teb = stack_config("lidar-real-params", "easy")
    mppi = stack_config("lidar-real-params-mppi", "easy")
    assert mppi.perception.mode == "lidar" and mppi.name == teb.name
    assert mppi.planning.local.kind == "mppi"
    assert teb.planning.local.kind == "teb"
    assert mppi.mapping == teb.mapping and mppi.planning.astar == teb.planning.astar
