"""MissionManager: goal states, distance remaining, recoveries, missions in order and looping."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from stack.config import SafetyConfig
from stack.core import Pose3D, RobotState
from stack.planning.local import GoalChecker
from stack.runtime import GlobalPlanSnapshot, LocalPlanSnapshot, MissionManager, SetGoal, StartMission
from stack.runtime.mission import remaining_along


def _state(x: float, y: float = 0.0, v: float = 1.0) -> RobotState:
    return RobotState(0.0, Pose3D(x, y, 0.46), v=v)


def test_goal_succeeds_within_tolerance():
    m = MissionManager(SafetyConfig(), GoalChecker(xy_tolerance=1.0))
    m.set_goal(SetGoal("g", 10.0, 0.0), 0.0)
    g = m.update(1.0, _state(0.0), None, None)
    assert g.state == "active" and g.distance_remaining == 10.0
    g = m.update(2.0, _state(9.5), None, None)
    assert g.state == "succeeded" and g.t_end == 2.0 and g.reason == ""


def test_distance_follows_the_global_path():
    path = np.array([[0.0, 0.0], [0.0, 5.0], [5.0, 5.0]])
    assert remaining_along(path, np.array([0.0, 0.0]), np.array([5.0, 5.0])) == 10.0
    m = MissionManager(SafetyConfig())
    m.set_goal(SetGoal("g", 5.0, 5.0), 0.0)
    plan = GlobalPlanSnapshot(0.5, "g", path, "ok", 10.0)
    g = m.update(1.0, _state(0.0, v=2.0), plan, None)
    assert g.distance_remaining == 10.0
    assert g.eta_s is None or g.eta_s > 0


def test_repeated_planning_failures_abort_with_a_reason():
    m = MissionManager(SafetyConfig(max_recoveries=2))
    m.set_goal(SetGoal("g", 10.0, 0.0), 0.0)
    g = None
    for k in range(4):
        fail = GlobalPlanSnapshot(float(k), "g", None, "no_path", reason="A* found no path")
        g = m.update(k + 0.5, _state(0.0), fail, None)
    assert g.state == "aborted" and g.recoveries == 3
    assert "recoveries" in g.reason and "A* found no path" in g.reason


def test_same_failed_plan_counts_once():
    m = MissionManager(SafetyConfig(max_recoveries=2))
    m.set_goal(SetGoal("g", 10.0, 0.0), 0.0)
    fail = GlobalPlanSnapshot(0.0, "g", None, "no_path")
    for k in range(5):
        g = m.update(k + 0.5, _state(0.0), fail, None)
    assert g.state == "active" and g.recoveries == 1


def test_collision_aborts():
    m = MissionManager(SafetyConfig())
    m.set_goal(SetGoal("g", 10.0, 0.0), 0.0)
    g = m.update(1.0, _state(2.0), None, None, collision="cube_3")
    assert g.state == "aborted" and "cube_3" in g.reason


def test_new_goal_preempts_and_cancel():
    m = MissionManager(SafetyConfig())
    m.set_goal(SetGoal("a", 10.0, 0.0), 0.0)
    m.set_goal(SetGoal("b", 0.0, 10.0), 1.0)
    assert m.goal.id == "b" and m.goal.state == "active"
    m.cancel(2.0)
    assert m.goal.state == "canceled" and m.goal.reason == "canceled by operator"
    assert m.update(3.0, _state(0.0, 10.0), None, None).state == "canceled"


def test_mission_runs_waypoints_in_order_and_loops():
    m = MissionManager(SafetyConfig())
    m.start_mission(StartMission("m", ((5.0, 0.0), (5.0, 5.0)), loop=True), 0.0)
    assert m.goal.id == "m-0" and (m.goal.x, m.goal.y) == (5.0, 0.0)
    m.update(1.0, _state(5.0, 0.0), None, None)
    assert m.goal.id == "m-1" and m.goal.state == "active" and m.missions["m"].index == 1
    m.update(2.0, _state(5.0, 5.0), None, None)
    assert m.goal.id == "m-2" and m.missions["m"].laps == 1 and m.missions["m"].index == 0
    m.cancel(3.0)
    assert m.missions["m"].state == "canceled"


def test_mission_without_loop_succeeds():
    m = MissionManager(SafetyConfig())
    m.start_mission(StartMission("m", ((1.0, 0.0),)), 0.0)
    m.update(1.0, _state(1.0), None, None)
    assert m.missions["m"].state == "succeeded"
    assert m.goal.state == "succeeded"


def test_goal_replacing_a_mission_cancels_it():
    m = MissionManager(SafetyConfig())
    m.start_mission(StartMission("m", ((5.0, 0.0), (9.0, 0.0))), 0.0)
    m.set_goal(SetGoal("other", 1.0, 1.0), 1.0)
    assert m.missions["m"].state == "canceled"


def _local(t: float, status: str) -> LocalPlanSnapshot:
    return LocalPlanSnapshot(t, "g", SimpleNamespace(status=status, reason="oscillating"))


def test_isolated_local_failures_far_apart_do_not_abort():
    """A long run with a transient TEB failure every 15 s (each followed by successful planning) must not
    accumulate to an abort; the same failures close together do."""
    m = MissionManager(SafetyConfig(max_recoveries=2, recovery_reset_s=10.0))
    m.set_goal(SetGoal("g", 100.0, 0.0), 0.0)
    plan = GlobalPlanSnapshot(0.0, "g", np.array([[0.0, 0.0], [100.0, 0.0]]), "ok", 100.0)
    t = 0.0
    for _ in range(8):
        for _k in range(150):  # 15 s at 10 Hz, ok
            t += 0.1
            g = m.update(t, _state(0.0), plan, _local(t, "ok"))
        t += 0.1
        g = m.update(t, _state(0.0), plan, _local(t, "failed"))
    assert g.state == "active" and g.recoveries == 8
    m2 = MissionManager(SafetyConfig(max_recoveries=2, recovery_reset_s=10.0))
    m2.set_goal(SetGoal("g", 100.0, 0.0), 0.0)
    for k in range(8):  # a failure every second
        t = float(k)
        g = m2.update(t, _state(0.0), plan, _local(t, "failed"))
        g = m2.update(t + 0.5, _state(0.0), plan, _local(t + 0.5, "ok"))
    assert g.state == "aborted" and "too many recoveries" in g.reason
    m3 = MissionManager(SafetyConfig(max_recoveries=2, recovery_reset_s=None))  # the former rule
    m3.set_goal(SetGoal("g", 100.0, 0.0), 0.0)
    for k in range(4):
        t = 20.0 * k
        g = m3.update(t, _state(0.0), plan, _local(t, "failed"))
        g = m3.update(t + 15.0, _state(0.0), plan, _local(t + 15.0, "ok"))
    assert g.state == "aborted"


def test_unreachable_goal_aborts_after_no_path_abort_s():
    # recoveries are forgotten between failures (recovery_reset_s 0): only the no-path timer can end it
    m = MissionManager(SafetyConfig(max_recoveries=100, recovery_reset_s=0.0, no_path_abort_s=10.0))
    m.set_goal(SetGoal("g", 10.0, 0.0), 0.0)
    g = None
    for k in range(12):
        fail = GlobalPlanSnapshot(float(k), "g", None, "no_path", reason="A* found no path")
        g = m.update(k + 0.5, _state(0.0), fail, None)
        if k < 10:
            assert g.state == "active", k
    assert g.state == "aborted" and g.reason.startswith("unreachable: A* found no path for 10.5 s")


def test_a_path_found_again_restarts_the_no_path_timer():
    m = MissionManager(SafetyConfig(max_recoveries=100, recovery_reset_s=0.0, no_path_abort_s=5.0))
    m.set_goal(SetGoal("g", 10.0, 0.0), 0.0)
    path = np.array([[0.0, 0.0], [10.0, 0.0]])
    for k in range(20):
        plan = (
            GlobalPlanSnapshot(float(k), "g", path, "ok", 10.0)
            if k % 4 == 0
            else GlobalPlanSnapshot(float(k), "g", None, "no_path")
        )
        g = m.update(k + 0.5, _state(0.0), plan, None)
    assert g.state == "active"


def test_non_finite_goal_is_aborted_at_once_never_driven():
    m = MissionManager(SafetyConfig())
    m.set_goal(SetGoal("g", float("nan"), 0.0), 0.0)
    assert m.goal.state == "aborted" and "finite" in m.goal.reason
    m.start_mission(StartMission("m", ((1.0, 0.0), (float("inf"), 0.0))), 0.0)
    m.update(1.0, _state(0.9), None, None)  # waypoint 0 reached -> waypoint 1 is not finite
    assert m.missions["m"].state == "aborted" and "waypoint 1" in m.missions["m"].reason


def test_finished_missions_are_pruned_to_keep_finished():
    m = MissionManager(SafetyConfig(), keep_finished=3)
    for k in range(6):
        m.start_mission(StartMission(f"m{k}", ((5.0, 0.0),)), float(k))
    assert list(m.missions) == ["m2", "m3", "m4", "m5"]
    assert [s.state for s in m.missions.values()] == ["canceled"] * 3 + ["active"]
