"""Goal validation at NavStack's entry: finite coordinates inside the global map, the field named."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.config import apply_params, load_preset
from stack.core import Costmap
from stack.runtime import GoalRejected, MapExtent, NavStack
from stack.runtime.goal_validation import check_goal, check_waypoints
from tests.app.fakes import fake_stages


@pytest.fixture
def nav() -> NavStack:
    config = load_preset("sim-tuned", world="easy")
    return NavStack(config, world="easy", runner="stepped", stages=fake_stages(config))


@pytest.mark.parametrize(
    ("x", "y", "field"),
    [
        (math.nan, 0.0, "x"),
        (0.0, math.inf, "y"),
        (500.0, 500.0, "x"),
        (1e4, -1e4, "x"),
        (0.0, -51.0, "y"),
        (True, 0.0, "x"),
        ("5", 0.0, "x"),
    ],
)
def test_bad_goals_are_refused_and_nothing_is_sent(nav, x, y, field):
    with pytest.raises(GoalRejected) as err:
        nav.set_goal(x, y)
    assert err.value.field == field and field in str(err.value)
    assert nav.current_goal() is None
    nav.runner.run_for(0.3)
    assert nav.latest("goal") is None


def test_extent_before_a_map_is_the_configured_square_and_then_the_published_map(nav):
    # no map yet: the 100 m square the mapping stage will build around the robot (at the origin)
    assert nav.map_extent() == MapExtent(-50.0, -50.0, 50.0, 50.0)
    assert nav.set_goal(49.0, -49.0)
    # a published global costmap (the fakes' 20 x 15 m) is what counts afterwards
    nav.runner.run_for(0.3)
    assert nav.map_extent() == MapExtent(-10.0, -7.5, 10.0, 7.5)
    with pytest.raises(GoalRejected, match="outside the global map"):
        nav.set_goal(12.0, 0.0)


def test_margin_is_configurable(nav):
    nav.patch_params({"safety.goal_map_margin_m": 5.0})
    assert nav.set_goal(54.0, 0.0)
    with pytest.raises(GoalRejected):
        nav.set_goal(56.0, 0.0)


def test_mission_waypoints_are_checked_each(nav):
    with pytest.raises(GoalRejected) as err:
        nav.start_mission([(1.0, 1.0), (2.0, math.nan)])
    assert err.value.field == "waypoints.1.y"
    with pytest.raises(GoalRejected) as err:
        nav.start_mission([(1.0, 1.0), (900.0, 0.0)])
    assert err.value.field == "waypoints.1.x"
    with pytest.raises(GoalRejected):
        nav.start_mission([])
    assert nav.missions() == {}


def test_bad_tolerance_is_refused(nav):
    with pytest.raises(GoalRejected) as err:
        nav.set_goal(1.0, 1.0, tolerance=math.nan)
    assert err.value.field == "tolerance"


def test_extent_of_a_costmap():
    cm = Costmap(0.0, "odom", np.zeros((4, 6), np.uint8), 0.5, (1.0, -2.0))
    assert MapExtent.of_costmap(cm) == MapExtent(1.0, -2.0, 4.0, 0.0)
    assert check_goal(np.float32(2.0), 1, None) == (2.0, 1.0)
    assert check_waypoints([(0, 0)], MapExtent.of_costmap(cm), margin=1.0) == ((0.0, 0.0),)


def test_margin_is_bounded():
    with pytest.raises(ValueError, match="goal_map_margin_m"):
        apply_params(load_preset("sim-tuned"), {"safety.goal_map_margin_m": -1})
