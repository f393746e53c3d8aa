"""The compiled TEB costs (:mod:`stack.planning.teb.kernels`) against the numpy formulation: residuals,
Jacobians, band costs, normal equations and the banded solve, identical to the bit on random bands; and the
compiled homotopy exploration against its Python formulation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.linalg import solveh_banded

from stack.core import LETHAL, Costmap, RobotModel
from stack.planning import TEBConfig
from stack.planning.teb import Band, explore_paths
from stack.planning.teb.costs import evaluate
from stack.planning.teb.obstacles import build_obstacle_field
from stack.planning.teb.optimizer import _assemble, _solve, make_weights, pack
from tests.stack.planning.teb.reference_costs import AssemblerReference, evaluate_reference
from tests.stack.planning.teb.reference_homotopy import explore_paths_reference

PRESETS = Path(__file__).resolve().parents[4] / "settings" / "presets"


def _config(name: str | None, **overrides: object) -> TEBConfig:
    data = {} if name is None else yaml.safe_load((PRESETS / f"{name}.yaml").read_text())["planning"]["teb"]
    data.update(overrides)
    return TEBConfig(**data)


def _scene(rng: np.random.Generator, discs: int = 4):
    """A 12 m x 12 m costmap with random lethal discs, and its obstacle field around the origin."""
    n, res = 120, 0.1
    yy, xx = np.mgrid[0:n, 0:n]
    x, y = -6.0 + (xx + 0.5) * res, -6.0 + (yy + 0.5) * res
    data = np.zeros((n, n), dtype=np.uint8)
    for _ in range(discs):
        cx, cy, r = rng.uniform(-1.0, 5.0), rng.uniform(-2.5, 2.5), rng.uniform(0.2, 0.8)
        data[(x - cx) ** 2 + (y - cy) ** 2 <= r * r] = LETHAL
    cm = Costmap(t=0.0, frame="odom", data=data, resolution=res, origin=(-6.0, -6.0))
    return build_obstacle_field(cm, (0.0, 0.0), 0.0, 5.0)


def _bands(rng: np.random.Generator, count: int) -> list[Band]:
    bands = []
    for _ in range(count):
        n = int(rng.integers(3, 40))
        xy = np.column_stack([np.linspace(0, rng.uniform(1.0, 7.0), n), rng.normal(0, 0.6, n)])
        th = rng.uniform(-3.5, 3.5, n)  # beyond +-pi too: the wrap must agree
        dts = rng.uniform(0.01, 0.8, n - 1)
        bands.append(Band(poses=np.column_stack([xy, th]), dts=dts))
    return bands


CASES = [
    (None, {}),
    ("real-params", {}),  # obstacle_cost_exponent 4
    ("sim-tuned", {}),
    ("real-params", {"free_goal_vel": True, "weight_inflation": 0.0, "max_vel_x_backwards": 0.5}),
]


@pytest.mark.parametrize(("name", "overrides"), CASES)
def test_compiled_costs_equal_the_numpy_formulation_bit_for_bit(name, overrides) -> None:
    cfg = _config(name, **overrides)
    rng = np.random.default_rng(7)
    for trial in range(12):
        fld = _scene(rng)
        bands = _bands(rng, int(rng.integers(1, 4)))
        via = rng.uniform(-1.0, 6.0, (int(rng.integers(0, 3)), 2))
        X, batch = pack(bands, float(rng.uniform(-0.5, 1.5)), float(rng.uniform(-1, 1)), via, 0.3)
        w = make_weights(cfg, 2.0 ** (trial % 4), RobotModel())
        blocks, costs = evaluate(X, batch, w, fld)
        ref_blocks, ref_costs = evaluate_reference(X, batch, w, fld)
        assert len(blocks) == len(ref_blocks)
        for bl, rb in zip(blocks, ref_blocks, strict=True):
            assert np.array_equal(bl.r, rb.r)
            assert np.array_equal(bl.J, rb.J)
            assert np.array_equal(bl.start, rb.start)
            assert np.array_equal(bl.band, rb.band)
        assert np.array_equal(costs, ref_costs)
        ab, g = _assemble(blocks, batch.free, X.size)
        ref_ab, ref_g = AssemblerReference(ref_blocks, batch.free, X.size)(ref_blocks)
        assert np.array_equal(ab, ref_ab)
        assert np.array_equal(g, ref_g)
        ab[-1] += 1e-2 * (ab[-1] + 1e-6) + (1.0 - batch.free)
        expect = solveh_banded(ab, -g, check_finite=False)
        assert np.array_equal(_solve(ab.copy(), -g), expect)


def test_an_obstacle_changes_the_compiled_costs() -> None:
    """The kernels read the field: the same band costs more next to a disc than in free space."""
    cfg = _config(None)
    rng = np.random.default_rng(3)
    bands = _bands(rng, 1)
    X, batch = pack(bands, 0.0, 0.0, np.zeros((0, 2)), 0.3)
    w = make_weights(cfg, 1.0, RobotModel())
    free_space = build_obstacle_field(
        Costmap(
            t=0.0, frame="odom", data=np.zeros((120, 120), np.uint8), resolution=0.1, origin=(-6.0, -6.0)
        ),
        (0.0, 0.0),
        0.0,
        5.0,
    )
    _, c_free = evaluate(X, batch, w, free_space)
    _, c_obst = evaluate(X, batch, w, _scene(np.random.default_rng(0)))
    assert c_obst[0] > c_free[0]


def test_compiled_homotopy_exploration_equals_the_python_formulation() -> None:
    """Same candidate paths, same order, to the bit, on random obstacle fields (one to many clusters)."""
    rng = np.random.default_rng(11)
    n_paths = 0
    for trial in range(40):
        fld = _scene(rng, discs=int(rng.integers(1, 9)))
        start = np.array([rng.uniform(-1.0, 0.5), rng.uniform(-1.0, 1.0)])
        goal = np.array([rng.uniform(4.0, 5.5), rng.uniform(-2.0, 2.0)])
        kw = dict(clearance=0.3, keypoint_offset=0.6, corridor_width=3.0, max_obstacles=6)
        kw["max_paths"] = 200 if trial % 4 else 5  # the cap, reached or not
        got = explore_paths(start, goal, fld, **kw)
        ref = explore_paths_reference(start, goal, fld, **kw)
        assert len(got) == len(ref)
        for a, b in zip(got, ref, strict=True):
            assert np.array_equal(a, b)
        n_paths += len(got)
    assert n_paths > 50  # the fields offered several classes, not just the straight line
