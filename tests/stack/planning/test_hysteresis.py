"""Route hysteresis of the global planner: two near-equal routes around an obstacle block under small cost
noise; the planner sticks to the current route and switches when it is blocked, much dearer, or the robot
left it."""

from __future__ import annotations

import numpy as np
import pytest

from stack.core import LETHAL, Costmap
from stack.planning import AStarConfig, AStarPlanner
from stack.planning.costmaps import inflated_costmap
from stack.planning.hysteresis import path_cost, path_passable, path_valid, prefer_current, prune_path

RES, N, ORIGIN = 0.1, 200, (-10.0, -10.0)  # 20 x 20 m
START, GOAL = (-7.0, 0.0), (7.0, 0.0)


def _block() -> np.ndarray:
    """Occupancy with a 4 x 4 m block at the centre: a north and a south route of equal length."""
    occ = np.zeros((N, N), dtype=bool)
    occ[80:120, 80:120] = True
    return occ


def _noisy(occ: np.ndarray, seed: int, *, extra: np.ndarray | None = None) -> Costmap:
    """The inflated costmap of ``occ`` plus small cost noise in free cells: per cell (0-5) and one offset
    (0-8) for each side of the block, so the two routes' costs differ by a few percent either way (plus
    ``extra``)."""
    cm = inflated_costmap(occ, RES, ORIGIN, inflation_radius=1.5)
    data = cm.data.astype(np.int32)
    free = data < 200
    rng = np.random.default_rng(seed)
    north, south = rng.integers(0, 9, size=2)
    side = np.where((ORIGIN[1] + (np.arange(N) + 0.5) * RES) > 0.0, north, south)[:, None]
    data = np.where(free, data + side + rng.integers(0, 6, size=data.shape), data)
    if extra is not None:
        data = np.where(free, np.maximum(data, extra), data)
    data = np.where(free, np.minimum(data, 252), data).astype(np.uint8)
    return Costmap(t=float(seed), frame="odom", data=data, resolution=RES, origin=ORIGIN)


def _side(path: np.ndarray) -> str:
    """'N' when the path passes the block (x = 0) north of it, else 'S'."""
    return "N" if path[np.argmin(np.abs(path[:, 0])), 1] > 0 else "S"


def test_without_hysteresis_the_noise_flips_the_route() -> None:
    """The premise: with margin 0 (the paper) small cost noise alone makes A* alternate routes."""
    planner = AStarPlanner(AStarConfig())
    sides = {_side(planner.plan(_noisy(_block(), s), START, GOAL).path) for s in range(12)}
    assert sides == {"N", "S"}


def test_sticks_to_the_current_route_under_cost_noise() -> None:
    planner = AStarPlanner(AStarConfig(switch_margin=0.15))
    occ = _block()
    plan = planner.plan(_noisy(occ, 0), START, GOAL)
    first = _side(plan.path)
    for s in range(1, 12):
        plan = planner.plan(_noisy(occ, s), START, GOAL, current=plan.path)
        assert plan.kept
        assert _side(plan.path) == first
        assert plan.t == float(s)  # stamped with the newest costmap's time


def test_switches_when_the_current_route_is_blocked() -> None:
    planner = AStarPlanner(AStarConfig(switch_margin=0.15))
    occ = _block()
    plan = planner.plan(_noisy(occ, 0), START, GOAL)
    first = _side(plan.path)
    rows = slice(120, 200) if first == "N" else slice(0, 80)
    occ[rows, 98:102] = True  # a wall across the current route
    cm = _noisy(occ, 1)
    assert not path_valid(cm, plan.path, START)
    new = planner.plan(cm, START, GOAL, current=plan.path)
    assert not new.kept and _side(new.path) != first


def test_switches_when_the_current_route_narrows_below_the_clearance() -> None:
    """A passage mapped 2.5 m wide across the current route: no inscribed cell on the path (the hysteresis
    alone would keep it), but narrower than twice ``min_clearance`` while the other route has it."""
    planner = AStarPlanner(AStarConfig(switch_margin=0.15, min_clearance=1.5))
    occ = _block()
    plan = planner.plan(_noisy(occ, 0), START, GOAL)
    first = _side(plan.path)
    ys = ORIGIN[1] + (np.arange(N) + 0.5) * RES
    occ[(ys > 4.5) if first == "N" else (ys < -4.5), 98:102] = True  # a wall 2.5 m off the block
    cm = _noisy(occ, 1)
    assert path_valid(cm, plan.path, START)
    new = planner.plan(cm, START, GOAL, current=plan.path)
    assert not new.kept and _side(new.path) != first


def test_switches_when_the_other_route_is_much_cheaper_but_not_when_slightly() -> None:
    planner = AStarPlanner(AStarConfig(switch_margin=0.15))
    occ = _block()
    plan = planner.plan(_noisy(occ, 0), START, GOAL)
    first = _side(plan.path)
    ys = ORIGIN[1] + (np.arange(N) + 0.5) * RES
    on_current = (ys > 2.0) if first == "N" else (ys < -2.0)
    for level, switch in ((25, False), (150, True)):  # a cost band over the current route's side
        extra = np.where(on_current[:, None], level, 0) * np.ones((1, N), dtype=np.int32)
        new = planner.plan(_noisy(occ, 1, extra=extra), START, GOAL, current=plan.path)
        assert new.kept is not switch
        assert (_side(new.path) != first) is switch


def test_fresh_plan_when_the_robot_left_the_path() -> None:
    planner = AStarPlanner(AStarConfig(switch_margin=0.15, keep_max_deviation=1.0))
    plan = planner.plan(_noisy(_block(), 0), START, GOAL)
    new = planner.plan(
        _noisy(_block(), 1), (-7.0, 2.5 if _side(plan.path) == "S" else -2.5), GOAL, current=plan.path
    )
    assert not new.kept


def test_path_helpers() -> None:
    path = np.stack([np.linspace(0.0, 10.0, 21), np.zeros(21)], axis=1)
    rest, dev = prune_path(path, (3.1, 0.4))
    assert rest[0, 0] == pytest.approx(3.0) and dev == pytest.approx(np.hypot(0.1, 0.4))
    data = np.zeros((20, 120), dtype=np.uint8)
    cm = Costmap(t=0.0, frame="odom", data=data, resolution=0.1, origin=(0.0, -1.0))
    cost = np.full(data.shape, 50.0)
    # 10 m at 50 per metre, plus 2 m straight on to a goal beyond the path's end.
    assert path_cost(cost, cm, path, (12.0, 0.0), neutral=50.0) == pytest.approx(600.0)
    assert path_valid(cm, path, (0.0, 0.0))
    data[5:15, 60] = LETHAL
    assert not path_valid(cm, path, (0.0, 0.0))
    assert path_valid(cm, path, (6.0, 0.0), escape_radius=0.5)  # the lethal cell is within the escape disc
    strict = np.full(data.shape, 50.0)
    assert path_passable(strict, cm, path, (0.0, 0.0))
    strict[10, 30] = np.inf  # an impassable cell on the path (x = 3 m)
    assert not path_passable(strict, cm, path, (0.0, 0.0))
    assert path_passable(strict, cm, path, (3.2, 0.0), escape_radius=0.5)
    assert prefer_current(100.0, 90.0, 0.15) and not prefer_current(100.0, 80.0, 0.15)
    assert prefer_current(100.0, None, 0.15)
