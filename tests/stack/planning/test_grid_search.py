"""Exact compiled A* (reduced-cost Dijkstra in a growing ellipse) against the pure-Python A* and scipy's plain
Dijkstra on the same graph: random cost fields, long detours (several ellipse rounds), unreachable goals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.planning import astar_grid
from stack.planning.grid_search import cells_cost, reduced_cost_astar
from tests.stack.planning.reference_astar import astar_grid_heap
from tests.stack.planning.test_astar import _dijkstra_cost


def _random_cost(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    cost = 50.0 + 0.8 * rng.integers(0, 253, size=(n, n)) * (rng.random((n, n)) < 0.3)
    cost[rng.random((n, n)) < 0.25] = np.inf
    return cost


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_random_fields_match_dijkstra_exactly(seed: int) -> None:
    cost = _random_cost(30, seed)
    s, g = (2, 3), (27, 25)
    cost[s] = np.inf  # the start may be impassable (the robot is there)
    cost[g] = 60.0
    ref = _dijkstra_cost(cost, s, g)
    cells, total, settled = astar_grid(cost, s, g, search_margin_cells=2.0)
    if not np.isfinite(ref):
        assert cells is None and total == math.inf
        return
    assert cells is not None and settled > 0
    assert total == pytest.approx(ref, rel=1e-9)
    assert cells_cost(cost, cells) == pytest.approx(total, rel=1e-12)
    arr = np.asarray(cells)
    assert tuple(arr[0]) == s and tuple(arr[-1]) == g
    assert np.all(np.abs(np.diff(arr, axis=0)).max(axis=1) == 1)
    assert np.all(np.isfinite(cost[arr[1:, 0], arr[1:, 1]]))
    py_cells, py_total, _ = astar_grid_heap(cost, s, g)
    assert py_total == pytest.approx(ref, rel=1e-9)


def test_long_detour_needs_several_rounds_and_stays_optimal() -> None:
    # A wall with the only gap far away: the first ellipse (1 cell of detour) cannot hold the path.
    cost = np.full((60, 60), 50.0)
    cost[5:60, 30] = np.inf
    s, g = (55, 25), (55, 35)
    one_round = reduced_cost_astar(cost, s, g, first_excess_cells=1e6)
    cells, total, settled = reduced_cost_astar(cost, s, g, first_excess_cells=1.0)
    assert cells is not None
    assert total == pytest.approx(_dijkstra_cost(cost, s, g), rel=1e-9)
    assert total == pytest.approx(one_round[1], rel=1e-12)
    assert min(i for i, _ in cells) < 5  # through the gap at the top
    assert settled > 0


def test_walled_in_goal_is_unreachable() -> None:
    cost = np.full((40, 40), 50.0)
    cost[18:23, 18:23] = np.inf
    cost[20, 20] = 50.0  # a free cell inside a closed box
    cells, total, _ = astar_grid(cost, (2, 2), (20, 20))
    assert cells is None and total == math.inf
    cells, total, _ = astar_grid(cost, (2, 2), (21, 21))  # an impassable goal
    assert cells is None
