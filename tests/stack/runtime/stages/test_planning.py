"""The global planner stage hands A* the current path for its route hysteresis, except on a new goal, after a
recovery, or when the robot has stopped making progress."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from stack.config import load_preset
from stack.core import Costmap
from stack.runtime.snapshots import GoalStatus
from stack.runtime.stage import Inputs
from stack.runtime.stages.planning import NO_PROGRESS_S, GlobalPlannerStage


class _Recorder:
    """A planner stand-in: records the ``current`` path it was given, returns a straight path."""

    def __init__(self) -> None:
        self.currents: list[np.ndarray | None] = []

    def plan(self, costmap, start, goal, *, current=None):  # noqa: ANN001, ANN201
        self.currents.append(current)
        return np.stack([np.linspace(start[0], goal[0], 10), np.linspace(start[1], goal[1], 10)], axis=1)


def _inputs(t: float, goal: GoalStatus, xy: tuple[float, float]) -> Inputs:
    cm = Costmap(t=t, frame="odom", data=np.zeros((100, 100), np.uint8), resolution=0.5, origin=(-25, -25))
    state = SimpleNamespace(pose=SimpleNamespace(x=xy[0], y=xy[1]))
    samples = {
        "map": SimpleNamespace(value=SimpleNamespace(global_=cm), stamp=t),
        "state": SimpleNamespace(value=state, stamp=t),
        "goal": SimpleNamespace(value=goal, stamp=t),
    }
    return Inputs(samples, t, frozenset({"map"}))


def test_current_path_passed_except_after_new_goal_recovery_or_no_progress() -> None:
    stage = GlobalPlannerStage(load_preset("real-params"))
    stage.setup()
    rec = _Recorder()
    stage.planner = rec
    goal = GoalStatus("g", 10.0, 0.0, "odom", 1.0, "active", 0.0)
    stage.step(_inputs(0.0, goal, (0.0, 0.0)), 0.0)
    stage.step(_inputs(0.5, goal, (0.4, 0.0)), 0.5)
    assert rec.currents[0] is None  # new goal
    assert rec.currents[1] is not None  # periodic replan: hysteresis may keep the path
    stage.step(
        _inputs(1.0, GoalStatus("g", 10.0, 0.0, "odom", 1.0, "active", 0.0, recoveries=1), (0.8, 0)), 1.0
    )
    assert rec.currents[2] is None  # a recovery since the last plan
    goal1 = GoalStatus("g", 10.0, 0.0, "odom", 1.0, "active", 0.0, recoveries=1)
    t, n = 1.5, len(rec.currents)
    while t < 1.0 + NO_PROGRESS_S + 1.0:  # the robot stands still at (0.8, 0)
        stage.step(_inputs(t, goal1, (0.8, 0.0)), t)
        t += 0.5
    given = rec.currents[n:]
    assert given[0] is not None and any(c is None for c in given)
    stage.step(_inputs(t, GoalStatus("h", 5.0, 5.0, "odom", 1.0, "active", t), (0.8, 0.0)), t)
    assert rec.currents[-1] is None  # new goal
