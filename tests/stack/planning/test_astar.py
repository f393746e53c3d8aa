"""Grid A*: optimality against an independent Dijkstra, impassable cells, unknown cells, goal tolerance,
smoothing safety and the replanning triggers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from stack.core import INSCRIBED, LETHAL, UNKNOWN, Costmap
from stack.planning import AStarConfig, AStarPlanner, astar_grid, path_blocked, step_costs
from stack.planning.path_smoothing import segment_max_cost


def _maze(n: int = 61, seed: int = 0) -> np.ndarray:
    """A perfect maze (walls lethal) of (n, n) cells by randomized depth-first carving, plus loops."""
    rng = np.random.default_rng(seed)
    grid = np.full((n, n), LETHAL, dtype=np.uint8)
    stack = [(1, 1)]
    grid[1, 1] = 0
    while stack:
        i, j = stack[-1]
        nbrs = [
            (i + di, j + dj)
            for di, dj in ((2, 0), (-2, 0), (0, 2), (0, -2))
            if 0 < i + di < n - 1 and 0 < j + dj < n - 1 and grid[i + di, j + dj] == LETHAL
        ]
        if not nbrs:
            stack.pop()
            continue
        ni, nj = nbrs[rng.integers(len(nbrs))]
        grid[(i + ni) // 2, (j + nj) // 2] = 0
        grid[ni, nj] = 0
        stack.append((ni, nj))
    # Knock out some walls to create loops (several competing routes) and add graded cost.
    walls = np.argwhere(grid[1:-1, 1:-1] == LETHAL) + 1
    for i, j in walls[rng.choice(len(walls), size=len(walls) // 6, replace=False)]:
        grid[i, j] = rng.integers(0, 200)
    return grid


def _dijkstra_cost(cost: np.ndarray, s: tuple[int, int], g: tuple[int, int]) -> float:
    """Independent reference: scipy's Dijkstra on the same 8-connected graph (no corner cutting)."""
    ny, nx = cost.shape
    rows, cols, vals = [], [], []
    idx = np.arange(ny * nx).reshape(ny, nx)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di == 0 and dj == 0:
                continue
            for i in range(ny):
                for j in range(nx):
                    ti, tj = i + di, j + dj
                    if not (0 <= ti < ny and 0 <= tj < nx) or not np.isfinite(cost[ti, tj]):
                        continue
                    if di and dj and not (np.isfinite(cost[i + di, j]) and np.isfinite(cost[i, j + dj])):
                        continue
                    rows.append(idx[i, j])
                    cols.append(idx[ti, tj])
                    vals.append(cost[ti, tj] * (math.sqrt(2) if di and dj else 1.0))
    graph = csr_matrix((vals, (rows, cols)), shape=(ny * nx, ny * nx))
    return float(dijkstra(graph, directed=True, indices=idx[s])[idx[g]])


def test_maze_cost_matches_dijkstra_within_one_percent() -> None:
    data = _maze(41)
    cm = Costmap(t=0.0, frame="odom", data=data, resolution=0.15, origin=(0.0, 0.0))
    cfg = AStarConfig()
    cost = step_costs(cm, cfg)
    s, g = (1, 1), (39, 39)
    cells, total, _ = astar_grid(cost, s, g)
    ref = _dijkstra_cost(cost, s, g)
    assert cells is not None and np.isfinite(ref)
    assert total == pytest.approx(ref, rel=0.01)
    assert total >= ref - 1e-6
    # The returned cells are 8-connected and avoid walls.
    arr = np.asarray(cells)
    assert np.all(np.abs(np.diff(arr, axis=0)).max(axis=1) == 1)
    assert np.all(data[arr[:, 0], arr[:, 1]] < INSCRIBED)
    # And re-summing the step costs gives the reported cost.
    steps = np.diff(arr, axis=0)
    lens = np.where(np.abs(steps).sum(axis=1) == 2, math.sqrt(2), 1.0)
    assert float(np.sum(lens * cost[arr[1:, 0], arr[1:, 1]])) == pytest.approx(total, rel=1e-9)


def test_planner_path_never_crosses_lethal_after_smoothing() -> None:
    data = _maze(41, seed=3)
    cm = Costmap(t=0.0, frame="odom", data=data, resolution=0.15, origin=(-1.0, 2.0))
    plan = AStarPlanner(AStarConfig()).plan(
        cm, cm.cell_to_world([[1, 1]])[0], cm.cell_to_world([[39, 39]])[0]
    )
    assert plan is not None and plan.reaches_goal
    cost = step_costs(cm, AStarConfig())
    for a, b in zip(plan.path[:-1], plan.path[1:], strict=True):
        assert np.isfinite(segment_max_cost(cm, cost, a, b))
    # Smoothing shortened the staircase but the path is no shorter than the straight line.
    assert plan.length >= math.dist(plan.path[0], plan.path[-1])


def test_open_field_is_straight_and_unknown_respected() -> None:
    data = np.zeros((100, 100), dtype=np.uint8)
    data[:, 50] = UNKNOWN
    cm = Costmap(t=0.0, frame="odom", data=data, resolution=0.1, origin=(0.0, 0.0))
    plan = AStarPlanner(AStarConfig()).plan(cm, (1.0, 5.0), (9.0, 5.0))
    assert plan is not None
    assert plan.length == pytest.approx(8.0, abs=0.05)
    assert np.allclose(plan.path[:, 1], 5.0, atol=0.1)
    assert AStarPlanner(AStarConfig(allow_unknown=False)).plan(cm, (1.0, 5.0), (9.0, 5.0)) is None


def test_goal_snap_radius_and_inscribed_walls() -> None:
    data = np.zeros((80, 80), dtype=np.uint8)
    data[30:50, 30:50] = LETHAL
    data[28:52, 28:52][data[28:52, 28:52] == 0] = INSCRIBED
    cm = Costmap(t=0.0, frame="odom", data=data, resolution=0.1, origin=(0.0, 0.0))
    planner = AStarPlanner(AStarConfig(goal_snap_radius=1.0))
    plan = planner.plan(cm, (1.0, 4.0), (4.0, 4.0))  # goal in the middle of the block: 1.2 m from free
    assert plan is None
    plan = planner.plan(cm, (1.0, 4.0), (3.6, 2.5))  # goal in the block, 0.8 m from free cells
    assert plan is not None and plan.reaches_goal
    end_cell = cm.world_to_cell(plan.path[-1])[0]
    assert data[end_cell[0], end_cell[1]] < INSCRIBED
    assert math.dist(plan.path[-1], (3.6, 2.5)) <= 1.0


def test_path_blocked_and_replan_triggers() -> None:
    data = np.zeros((60, 60), dtype=np.uint8)
    cm = Costmap(t=0.0, frame="odom", data=data, resolution=0.1, origin=(0.0, 0.0))
    planner = AStarPlanner(AStarConfig(replan_rate_hz=2.0))
    plan = planner.plan(cm, (0.5, 3.0), (5.5, 3.0))
    assert plan is not None and not path_blocked(cm, plan.path)
    assert not planner.needs_replan(plan, cm, 0.2, (5.5, 3.0))
    assert planner.needs_replan(plan, cm, 0.5, (5.5, 3.0))  # periodic 2 Hz tick
    assert planner.needs_replan(plan, cm, 0.2, (5.0, 1.0))  # new goal
    blocked = data.copy()
    blocked[25:35, 38:42] = LETHAL
    cm2 = Costmap(t=0.1, frame="odom", data=blocked, resolution=0.1, origin=(0.0, 0.0))
    assert path_blocked(cm2, plan.path)
    assert planner.needs_replan(plan, cm2, 0.2, (5.5, 3.0))
    assert not path_blocked(cm2, plan.path, from_xy=(4.5, 3.0))  # the block is behind


def test_start_inside_inscribed_zone_escapes() -> None:
    data = np.zeros((60, 60), dtype=np.uint8)
    data[28:33, 10:50] = LETHAL
    data[24:28, 10:50] = INSCRIBED
    cm = Costmap(t=0.0, frame="odom", data=data, resolution=0.1, origin=(0.0, 0.0))
    plan = AStarPlanner(AStarConfig()).plan(cm, (3.0, 2.6), (3.0, 1.0))
    assert plan is not None
    cells = cm.world_to_cell(plan.path)
    assert np.all(data[cells[:, 0], cells[:, 1]] != LETHAL)


def test_min_clearance_prefers_the_wide_passage_and_falls_back_when_only_a_narrow_one_exists():
    """A wall with a 2.0 m gap on the straight line and a 4 m gap 6 m aside: plain A* takes the narrow gap
    (the local planner's clearance cannot pass it: real-params deadlock), min_clearance 1.1 m the wide one;
    with the wide gap closed it falls back to the narrow gap instead of failing."""
    from stack.planning import AStarConfig, AStarPlanner
    from stack.planning.costmaps import inflated_costmap

    res, n = 0.1, 200
    occ = np.zeros((n, n), dtype=bool)  # 20 x 20 m, origin (-10, -10); wall at x in [0, 0.4]
    ys = -10.0 + (np.arange(n) + 0.5) * res
    wall = (np.abs(ys) > 1.0) & ~((ys > 5.0) & (ys < 9.0))
    occ[wall, 100:104] = True
    cm = inflated_costmap(occ, res, (-10.0, -10.0), inflation_radius=1.5)
    plain = AStarPlanner(AStarConfig()).plan(cm, (-5.0, 0.0), (5.0, 0.0))
    safe = AStarPlanner(AStarConfig(min_clearance=1.1)).plan(cm, (-5.0, 0.0), (5.0, 0.0))
    at_wall = lambda p: p.path[np.argmin(np.abs(p.path[:, 0] - 0.2)), 1]  # noqa: E731
    assert abs(at_wall(plain)) < 1.0
    assert 5.0 < at_wall(safe) < 9.0
    occ[(ys > 5.0) & (ys < 9.0), 100:104] = True
    cm2 = inflated_costmap(occ, res, (-10.0, -10.0), inflation_radius=1.5)
    back = AStarPlanner(AStarConfig(min_clearance=1.1)).plan(cm2, (-5.0, 0.0), (5.0, 0.0))
    assert back is not None and abs(at_wall(back)) < 1.0
