"""The registry behind ``planning.local.kind``: TEB by default, an unknown kind refused naming the key, and a
third planner added as one class plus one registration, driving a real episode on the easy world."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.bench import EpisodeHooks, EpisodeSpec, Protocol, run_episode
from stack.config import ParamError, apply_params, load_preset
from stack.core import Costmap, RobotModel, RobotState, VelocityCommand
from stack.planning import TEBPlanner
from stack.planning.local import (
    LocalPlan,
    RecoveringPlanner,
    build_local_planner,
    local_planner_kinds,
    register_local_planner,
    unregister_local_planner,
)
from stack.runtime.stages.planning import LocalPlannerStage

MAX_SPEED = 0.8  # m/s


class StraightPlanner:
    """Turns towards the global path's end and drives straight at it, never faster than ``MAX_SPEED``."""

    def __init__(self, config: object, *, robot: RobotModel) -> None:
        self.config = config
        self.robot = robot

    def step(
        self, state: RobotState, global_path: np.ndarray, local_costmap: Costmap, *, t: float
    ) -> LocalPlan:
        gx, gy = global_path[-1]
        err = math.atan2(gy - state.pose.y, gx - state.pose.x) - state.pose.yaw
        err = (err + math.pi) % (2 * math.pi) - math.pi
        v = MAX_SPEED * max(0.0, math.cos(err))
        pose = np.array([[state.pose.x, state.pose.y, state.pose.yaw]])
        return LocalPlan(t, VelocityCommand(t, v, float(np.clip(2.0 * err, -1.0, 1.0))), pose, np.zeros(0))

    def reset(self) -> None:
        pass

    def set_config(self, config: object) -> None:
        self.config = config


@pytest.fixture
def straight():
    register_local_planner("straight", StraightPlanner, "planning.local")
    yield "straight"
    unregister_local_planner("straight")


def test_teb_is_the_default_and_comes_wrapped_in_the_recoveries() -> None:
    assert "teb" in local_planner_kinds()
    planner = build_local_planner(load_preset("real-params"))
    assert isinstance(planner, RecoveringPlanner) and isinstance(planner.planner, TEBPlanner)


def test_the_manoeuvres_are_off_by_default_and_switched_on_live() -> None:
    old = load_preset("real-params")
    stage = LocalPlannerStage(old)
    stage.setup()
    assert not stage.planner.manoeuvre_config.enabled
    new = apply_params(
        old, {"planning.local.manoeuvre.enabled": True, "planning.local.manoeuvre.reverse_dist": 0.8}
    )
    stage.config = new
    stage.configure(old, new)
    assert stage.planner.manoeuvre_config == new.planning.local.manoeuvre
    assert isinstance(stage.planner.planner, TEBPlanner)
    with pytest.raises(ParamError) as err:
        apply_params(old, {"planning.local.manoeuvre.reverse_dist": -1.0})
    assert err.value.key == "planning.local.manoeuvre.reverse_dist"


def test_an_unknown_kind_is_refused_naming_the_key() -> None:
    with pytest.raises(ParamError) as err:
        apply_params(load_preset("sim-tuned"), {"planning.local.kind": "nope"})
    assert err.value.key == "planning.local.kind" and "(known: mppi, teb)" in str(err.value)


def test_changing_the_kind_rebuilds_the_stage_planner(straight) -> None:
    old = load_preset("sim-tuned")
    stage = LocalPlannerStage(old)
    stage.setup()
    new = apply_params(old, {"planning.local.kind": straight})
    stage.config = new
    stage.configure(old, new)
    assert isinstance(stage.planner.planner, StraightPlanner)


def test_a_registered_planner_drives_an_episode_on_the_easy_world(straight) -> None:
    protocol = Protocol(timeout_factor=0.0, timeout_margin_s=6.0)
    hooks = EpisodeHooks(params={"planning.local.kind": straight})
    r = run_episode(EpisodeSpec("lidar-sim-tuned", "easy", "10m", 0, 3), protocol=protocol, hooks=hooks)
    start = np.asarray(r.start[:2])
    goal = np.asarray(r.goal_xy)
    assert r.outcome in ("timeout", "goal_reached") and not r.stage_errors
    assert r.final_distance < np.hypot(*(goal - start)) - 3.0  # made progress towards the goal
    traj = np.asarray(r.trajectory)
    speeds = np.hypot(*np.diff(traj[:, 1:3], axis=0).T) / np.diff(traj[:, 0])
    assert speeds.max() <= MAX_SPEED + 0.05 and speeds.max() > 0.5 * MAX_SPEED


def test_the_stage_imports_no_concrete_planner() -> None:
    import ast
    import inspect

    import stack.runtime.stages.planning as stages

    tree = ast.parse(inspect.getsource(stages))
    names = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    names += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    assert "stack.planning.local" in names and not any("teb" in (n or "") for n in names)
