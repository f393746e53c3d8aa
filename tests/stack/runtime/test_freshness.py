"""A costmap that fell behind is stale: the gate waits for a fresh one, the local planner plans no band on
it, and the global planner's "no path" on it never counts toward an abort."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from stack.config import SafetyConfig, load_preset
from stack.core import Costmap, Pose3D, RobotState
from stack.runtime import CommandGate, GlobalPlanSnapshot, MissionManager, SetGoal
from stack.runtime.freshness import map_staleness
from stack.runtime.mailbox import Sample
from stack.runtime.snapshots import GoalStatus
from stack.runtime.stage import Inputs
from stack.runtime.stages.planning import GlobalPlannerStage, LocalPlannerStage
from tests.stack.runtime.test_command_gate import _inputs as gate_inputs


def _costmap(t: float = 0.0) -> Costmap:
    """A free 50 x 50 m map centred on the origin."""
    return Costmap(t=t, frame="odom", data=np.zeros((100, 100), np.uint8), resolution=0.5, origin=(-25, -25))


def _map(t: float) -> SimpleNamespace:
    cm = _costmap(t)
    return SimpleNamespace(local=cm, local_inflated=cm, global_=cm, output=SimpleNamespace())


def test_map_staleness_reasons():
    cm = _costmap()
    assert map_staleness(cm, 0.3, (0.0, 0.0), 1.0) == ""
    assert map_staleness(None, 0.3, (0.0, 0.0), 1.0) == "no map"
    assert map_staleness(cm, float("inf"), (0.0, 0.0), 1.0) == "no map"
    assert map_staleness(cm, 1.34, (0.0, 0.0), 1.0) == "map 1.3 s old"
    assert map_staleness(cm, 0.3, (30.0, 0.0), 1.0) == "robot outside the map"


def test_gate_waits_for_a_fresh_map():
    cfg = load_preset("sim-tuned")
    gate = CommandGate(cfg)
    timeout = cfg.safety.map_timeout_s
    base = gate_inputs(1.0)
    samples = {n: base.sample(n) for n in gate.inputs}

    def cmd(map_t: float | None, x: float = 0.0):
        s = dict(samples)
        s["map"] = None if map_t is None else Sample(_map(map_t), map_t, 1)
        s["state"] = Sample(RobotState(0.95, Pose3D(x, 0.0, 0.0)), 0.95, 1)
        return gate.step(Inputs(s, 1.0, frozenset()), 1.0)["cmd"]

    assert cmd(0.9).v > 0.0  # a fresh map: drive
    assert cmd(None).v > 0.0  # no map at all is the local planner's business (no plan without one)
    late = cmd(1.0 - timeout - 0.1)
    assert (late.v, late.omega, late.reason) == (0.0, 0.0, "stale_map")
    assert cmd(0.9, x=40.0).reason == "stale_map"  # the robot has left the map


def _state(x: float) -> SimpleNamespace:
    return SimpleNamespace(pose=SimpleNamespace(x=x, y=0.0))


def _plan_inputs(t: float, map_t: float, goal: GoalStatus, x: float = 0.0) -> Inputs:
    samples = {
        "map": Sample(_map(map_t), map_t, 1),
        "state": Sample(_state(x), t, 1),
        "goal": Sample(goal, 0.0, 1),
        "map_odom": None,
    }
    return Inputs(samples, t, frozenset({"map"}))


def test_no_path_on_a_stale_map_is_marked_as_such():
    stage = GlobalPlannerStage(load_preset("sim-tuned"))
    stage.setup()
    stage.planner = SimpleNamespace(plan=lambda *a, **k: None)  # A* finds nothing
    goal = GoalStatus("g", 10.0, 0.0, "odom", 1.0, "active", 0.0)
    fresh = stage.step(_plan_inputs(1.0, 0.9, goal), 1.0)["global_plan"]
    assert fresh.status == "no_path" and fresh.stale_map == "" and fresh.reason == "A* found no path"
    stale = stage.step(_plan_inputs(2.0, 0.4, goal), 2.0)["global_plan"]
    assert stale.status == "no_path" and stale.stale_map == "map 1.6 s old"
    assert "stale map" in stale.reason and stage.info()["last_plan"].startswith("waiting:")


def test_local_planner_plans_no_band_on_a_stale_map():
    stage = LocalPlannerStage(load_preset("sim-tuned"))
    stage.setup()
    calls = []
    stage.planner = SimpleNamespace(step=lambda *a, **k: calls.append(1), reset=lambda: None)
    goal = GoalStatus("g", 10.0, 0.0, "odom", 1.0, "active", 0.0)
    plan = GlobalPlanSnapshot(0.5, "g", np.array([[0.0, 0.0], [10.0, 0.0]]), "ok", 10.0)
    inputs = _plan_inputs(3.0, 1.0, goal)
    samples = {n: inputs.sample(n) for n in ("map", "state", "goal", "map_odom")}
    samples["global_plan"] = Sample(plan, 0.5, 1)
    samples["state"] = Sample(RobotState(3.0, Pose3D()), 3.0, 1)
    assert stage.step(Inputs(samples, 3.0, frozenset()), 3.0) is None
    assert calls == [] and stage.info()["status"] == "waiting: map 2.0 s old"


def test_no_path_on_stale_maps_never_aborts_and_is_shown():
    safety = SafetyConfig(max_recoveries=2, no_path_abort_s=5.0)
    m = MissionManager(safety)
    m.set_goal(SetGoal("g", 10.0, 0.0), 0.0)
    state = RobotState(0.0, Pose3D(0.0, 0.0, 0.46))
    g = None
    for k in range(40):  # 20 s of "no path" on maps that fell behind: far past both abort rules
        stale = GlobalPlanSnapshot(0.5 * k, "g", None, "no_path", stale_map="map 2.1 s old")
        g = m.update(0.5 * k + 0.1, state, stale, None)
    assert g.state == "active" and g.recoveries == 0
    assert g.waiting == "no path on a stale map (map 2.1 s old)"
    for k in range(40, 50):  # the same on fresh maps: counted, aborted
        g = m.update(0.5 * k + 0.1, state, GlobalPlanSnapshot(0.5 * k, "g", None, "no_path"), None)
    assert g.state == "aborted" and g.waiting == ""
