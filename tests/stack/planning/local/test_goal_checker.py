"""The one goal checker: tolerance to the goal itself, per-goal tolerance, optional yaw, and the local planner
stage and the mission manager agreeing on it (the planner can no longer stop short of an active goal)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from stack.config import apply_params, load_preset
from stack.core import Costmap, Pose3D, RobotState
from stack.planning.local import GoalChecker, goal_checker
from stack.runtime import GlobalPlanSnapshot, LocalPlanSnapshot, MissionManager, SetGoal
from stack.runtime.stage import Inputs
from stack.runtime.stages.planning import LocalPlannerStage


def _state(x: float, y: float = 0.0, yaw: float = 0.0) -> RobotState:
    return RobotState(0.0, Pose3D(x=x, y=y, yaw=yaw), v=0.5)


def test_tolerance_is_to_the_goal_and_a_goal_may_carry_its_own() -> None:
    checker = GoalChecker(xy_tolerance=1.0)
    assert checker.reached(_state(9.01), (10.0, 0.0))
    assert not checker.reached(_state(8.99), (10.0, 0.0))
    assert checker.distance(_state(7.0, 4.0), (10.0, 0.0)) == pytest.approx(5.0)
    assert not checker.reached(_state(9.5), (10.0, 0.0), xy_tolerance=0.3)
    assert checker.reached(_state(7.5), (10.0, 0.0), xy_tolerance=3.0)


def test_yaw_is_checked_only_when_the_goal_has_one_and_a_tolerance_is_set() -> None:
    strict = GoalChecker(xy_tolerance=1.0, yaw_tolerance=0.2)
    assert strict.reached(_state(9.5, yaw=2.0), (10.0, 0.0))  # no goal yaw
    assert not strict.reached(_state(9.5, yaw=2.0), (10.0, 0.0), goal_yaw=0.0)
    assert strict.reached(_state(9.5, yaw=math.pi - 0.1), (10.0, 0.0), goal_yaw=-math.pi + 0.05)  # wraps
    assert GoalChecker(1.0, None).reached(_state(9.5, yaw=2.0), (10.0, 0.0), goal_yaw=0.0)


def test_config_builds_the_checker_and_refuses_bad_tolerances() -> None:
    cfg = apply_params(load_preset("real-params"), {"planning.local.xy_goal_tolerance": 0.4})
    assert goal_checker(cfg.planning.local) == GoalChecker(0.4, 1.0)
    with pytest.raises(ValueError, match="planning.local.xy_goal_tolerance"):
        apply_params(cfg, {"planning.local.xy_goal_tolerance": -1.0})


def _inputs(state: RobotState, goal, path: np.ndarray) -> Inputs:
    cm = Costmap(t=0.0, frame="odom", data=np.zeros((200, 200), np.uint8), resolution=0.1, origin=(-5, -10))
    values = {
        "state": state,
        "goal": goal,
        "global_plan": GlobalPlanSnapshot(0.0, goal.id, path, "ok"),
        "map": SimpleNamespace(local=cm),
    }
    samples = {k: SimpleNamespace(value=v, stamp=0.0) for k, v in values.items()}
    return Inputs(samples, 0.0, frozenset(samples))


def test_planner_stage_and_mission_agree_when_the_plan_ends_short_of_the_goal() -> None:
    """The goal's cell is impassable: A*'s path ends 0.9 m short of it. A robot 0.3 m from the path's end
    is 1.2 m from the goal: neither the planner stage nor the mission calls it reached (the planner used to
    stop there, "goal_reached", while the mission stayed active); 0.95 m from the goal both do."""
    cfg = load_preset("real-params")
    stage = LocalPlannerStage(cfg)
    stage.setup()
    mission = MissionManager(cfg.safety, goal_checker(cfg.planning.local))
    mission.set_goal(SetGoal("g", 10.0, 0.0), 0.0)
    path = np.stack([np.linspace(0.0, 9.1, 92), np.zeros(92)], axis=1)
    for x, reached in ((8.8, False), (9.05, True)):
        st = _state(x)
        out = stage.step(_inputs(st, mission.goal, path), 0.0)["local_plan"]
        assert (out.status == "goal_reached") is reached
        assert out.cmd.v == 0.0 if reached else out.cmd.v > 0.0
        after = mission.update(0.1, st, None, LocalPlanSnapshot(0.1, "g", out.plan))
        assert (after.state == "succeeded") is reached
