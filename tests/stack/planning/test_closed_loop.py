"""Closed loop in the simulator on ground-truth costmaps: A* + TEB reach the 10 m goal without collision (the
goal checked as the local planner stage checks it)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from stack.planning import AStarConfig, AStarPlanner, GoalChecker, TEBConfig, TEBPlanner, inflated_costmap

PRESETS = Path(__file__).resolve().parents[3] / "settings" / "presets"


@pytest.mark.slow
@pytest.mark.parametrize("world_name", ["easy", "medium"])
@pytest.mark.parametrize("preset", ["sim-tuned", "real-params"])
def test_reaches_10m_goal_without_collision(world_name: str, preset: str) -> None:
    sim_mod = pytest.importorskip("stack.sim")
    from stack.worlds import load_world, rasterize_colliders

    world = load_world(world_name)
    sim = sim_mod.Simulator(world, seed=0)
    occ = rasterize_colliders(world, 0.15)
    costmap = inflated_costmap(occ.occupied, 0.15, occ.origin)
    section = yaml.safe_load((PRESETS / f"{preset}.yaml").read_text())["planning"]
    astar = AStarPlanner(AStarConfig(**section.get("astar", {})))
    teb = TEBPlanner(TEBConfig(**section["teb"]))
    checker = GoalChecker(section["local"]["xy_goal_tolerance"])
    g = world.spec.goals["10m"]
    goal = (g.x, g.y)
    st, plan, dt = sim.state, None, 1.0 / 12.0
    statuses = []
    for _ in range(int(40.0 / dt)):
        xy = (st.pose.x, st.pose.y)
        if astar.needs_replan(plan, costmap, sim.t, goal, xy):
            plan = astar.plan(costmap, xy, goal) or plan
        assert plan is not None
        if checker.reached(st, goal):
            statuses.append("goal_reached")
            break
        out = teb.step(st, plan.path, costmap, t=sim.t)
        statuses.append(out.status)
        st = sim.step(out.cmd.v, out.cmd.omega, dt)
        assert sim.collision is None, f"collision {sim.collision}"
    assert statuses[-1] == "goal_reached"
    assert math.dist((st.pose.x, st.pose.y), goal) <= 2.0  # the benchmark's success radius
    assert np.mean([s == "ok" for s in statuses[:-1]]) > 0.9
