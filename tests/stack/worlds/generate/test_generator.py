"""Procedural worlds: every family loadable and feasible, determinism by seed, replaced seeds, goals,
parameter ranges, and the simulator driving in a generated world."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.sim import Simulator
from stack.worlds import load_world
from stack.worlds.generate import (
    FAMILIES,
    FAMILY_RANGES,
    GOAL_DISTANCES,
    InfeasibleWorldError,
    check_feasible,
    derive_seed,
    generate,
    reachability,
    write_world,
)
from stack.worlds.generate import generator as gen


@pytest.mark.parametrize("family", FAMILIES)
def test_every_family_writes_a_loadable_feasible_world(family, tmp_path):
    g = generate(family, 11)
    path = write_world(g.spec, g.heights, tmp_path / f"{family}.yaml")
    world = load_world(path)
    assert world.spec == g.spec.model_copy(update={"terrain": world.spec.terrain})
    assert (world.heights is not None) == (family in ("rolling", "slope", "mixed"))
    if world.heights is not None:
        assert (tmp_path / f"{family}_heightfield.npy").exists()
        np.testing.assert_array_equal(world.heights, g.heights)
    info = world.spec.generator
    assert (info.family, info.requested_seed, info.seed) == (family, 11, derive_seed(11, info.attempt))
    assert set(info.params) == set(FAMILY_RANGES[family])
    # the file as loaded, searched again from scratch: every goal at its distance, reached, and where the
    # robot can stand in any heading
    reach = reachability(world)
    assert reach.start_free and set(world.spec.goals) == set(GOAL_DISTANCES)
    for name, goal in world.spec.goals.items():
        assert math.hypot(goal.x, goal.y) == pytest.approx(GOAL_DISTANCES[name], abs=1e-3)
        assert reach.reaches(goal.x, goal.y, 1.0) and reach.stands(goal.x, goal.y)
    counts = world.counts()
    if family in ("grass", "mixed"):
        assert counts["grass"] >= 1
    if family == "gates":
        assert counts["tree"] > 20


@pytest.mark.parametrize(("family", "seed"), [("grass", 5), ("grass", 12), ("grass", 19), ("mixed", 6)])
def test_grass_lies_across_the_routes_and_every_goal_stays_on_free_ground(family, seed):
    from stack.worlds.generate.families import GOAL_CLEAR, START_CLEAR

    spec = generate(family, seed).spec
    assert spec.grass
    for patch in spec.grass:
        c, s = math.cos(patch.yaw), math.sin(patch.yaw)
        # corners of the patch: none within GOAL_CLEAR of a goal, the near edge clear of the start
        for goal in spec.goals.values():
            dx, dy = goal.x - patch.x, goal.y - patch.y
            u = abs(c * dx + s * dy) - 0.5 * patch.size[0]
            v = abs(-s * dx + c * dy) - 0.5 * patch.size[1]
            assert math.hypot(max(u, 0.0), max(v, 0.0)) >= GOAL_CLEAR - 1e-3
        assert math.hypot(patch.x, patch.y) - 0.5 * patch.size[0] >= START_CLEAR - 1e-3


def test_same_seed_same_files_other_seed_other_world(tmp_path):
    a = generate("mixed", 5)
    b = generate("mixed", 5)
    pa = write_world(a.spec, a.heights, tmp_path / "a" / "w.yaml")
    pb = write_world(b.spec, b.heights, tmp_path / "b" / "w.yaml")
    assert pa.read_bytes() == pb.read_bytes()
    assert (pa.parent / "w_heightfield.npy").read_bytes() == (pb.parent / "w_heightfield.npy").read_bytes()
    c = generate("mixed", 6)
    assert c.spec.obstacles != a.spec.obstacles and not np.array_equal(c.heights, a.heights)


def test_gate_openings_follow_the_parameter():
    g = generate("gates", 2, {"gap_width": 3.5, "row_spacing": 6.0})
    assert g.spec.generator.params["gap_width"] == 3.5
    trees = [o for o in g.spec.obstacles if o.kind == "tree"]
    rows: dict[int, list] = {}
    for t in trees:
        rows.setdefault(round(t.x / 6.0), []).append(t)
    gaps = []
    for row in rows.values():
        row.sort(key=lambda t: t.y)
        edges = [b.y - b.crown_radius - (a.y + a.crown_radius) for a, b in zip(row, row[1:], strict=False)]
        gaps.append(max(edges))
    assert len(gaps) >= 6
    assert gaps == pytest.approx([3.5] * len(gaps), abs=1e-3)
    assert all(t.lowest_branch_z - t.ground_z < 1.2 for t in trees)  # below the body: they block


def test_an_infeasible_seed_is_replaced_by_a_derived_one(monkeypatch):
    real = gen.reachability
    calls = []

    def fail_twice(world, cfg):
        r = real(world, cfg)
        calls.append(r)
        return r if len(calls) > 2 else type(r)(r.maps, np.zeros_like(r.reached), r.start_free, 0, 0)

    monkeypatch.setattr(gen, "reachability", fail_twice)
    g = generate("forest", 7)
    info = g.spec.generator
    assert (info.requested_seed, info.attempt, g.attempts) == (7, 2, 3)
    assert info.seed == derive_seed(7, 2) and len({7, derive_seed(7, 1), derive_seed(7, 2)}) == 3
    # the world is the one its recorded seed makes: regenerating from that seed (attempt 0) gives it back
    monkeypatch.setattr(gen, "reachability", real)
    again = generate("forest", info.seed)
    assert again.spec.obstacles == g.spec.obstacles and again.spec.goals == g.spec.goals


def test_no_feasible_world_raises(monkeypatch):
    real = gen.reachability
    monkeypatch.setattr(
        gen, "reachability", lambda w, c: (r := real(w, c)).__class__(r.maps, r.reached, False, 0, 0)
    )
    with pytest.raises(InfeasibleWorldError, match="3 seeds derived from 4"):
        generate("grass", 4, max_attempts=3)


def test_derive_seed_is_deterministic_and_spread():
    assert derive_seed(42, 0) == 42
    seeds = [derive_seed(42, k) for k in range(1, 50)]
    assert seeds == [derive_seed(42, k) for k in range(1, 50)]
    assert len(set(seeds)) == 49 and all(0 <= s < 2**31 for s in seeds)


def test_parameters_out_of_range_or_unknown_are_refused():
    with pytest.raises(ValueError, match=r"gap_width=2.* out of range \[2.6, 3.8\]"):
        generate("gates", 0, {"gap_width": 2.0})
    with pytest.raises(ValueError, match="unknown parameter.*wavelength.*'gates'"):
        generate("gates", 0, {"wavelength": 10.0})
    with pytest.raises(ValueError, match="unknown family"):
        generate("desert", 0)  # type: ignore[arg-type]


def test_the_slope_family_reaches_the_robots_limit_and_the_simulator_drives_it():
    g = generate("slope", 3, {"slope_deg": 29.0, "ramp_heading_deg": 0.0})
    world = g.world()
    x = np.linspace(0.0, 40.0, 400)
    assert world.ground_slope_deg(x, np.zeros_like(x)).max() == pytest.approx(29.0, abs=0.1)
    assert check_feasible(world).feasible
    sim = Simulator(world, seed=1)
    for _ in range(5):
        state = sim.step(1.0, 0.0, 0.1)
    assert sim.collision is None and not sim.slope_impassable
    assert state.pose.x > 0.2 and np.isfinite(state.pose.z)
    scan = sim.lidar_scan()
    assert len(scan.points) > 1000
