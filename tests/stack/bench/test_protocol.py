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


def test_manoeuvre_configuration_is_real_params_with_the_manoeuvres_on() -> None:
    assert "lidar-real-params-manoeuvre" in CONFIG_NAMES
    plain = stack_config("lidar-real-params", "hard")
    on = stack_config("lidar-real-params-manoeuvre", "hard")
    assert on.planning.local.manoeuvre.enabled and not plain.planning.local.manoeuvre.enabled
    # the paper's row stays forward only, and only the manoeuvre switch differs
    assert plain.planning.teb.max_vel_x_backwards == on.planning.teb.max_vel_x_backwards == 0.0
    off = on.planning.local.manoeuvre.model_copy(update={"enabled": False})
    assert on.planning.local.model_copy(update={"manoeuvre": off}) == plain.planning.local
    assert on.mapping == plain.mapping and on.planning.teb == plain.planning.teb
