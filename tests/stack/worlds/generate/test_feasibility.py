"""The SE(2) feasibility search: walls, the footprint's turns (where a disc search is fooled), crowns by
height, slopes by the wheel-contact plane, rotation in place and reversing."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from stack.core.robot import RobotModel
from stack.worlds import World, WorldSpec, parse_world, rasterize_colliders
from stack.worlds.generate import FeasibilityConfig, check_feasible


def _wall(i: int, x0: float, x1: float, y0: float, y1: float) -> dict:
    return {
        "kind": "wall",
        "id": f"w{i}",
        "x": (x0 + x1) / 2,
        "y": (y0 + y1) / 2,
        "z": 1.0,
        "size": [x1 - x0, y1 - y0, 2.0],
    }


def _world(obstacles: list[dict], goal: tuple[float, float], extent=(-4.0, 14.0, -6.0, 13.0)) -> World:
    return parse_world(
        {
            "name": "t",
            "terrain": {"kind": "flat", "extent": list(extent)},
            "obstacles": obstacles,
            "goals": {"g": {"x": goal[0], "y": goal[1]}},
        }
    )


def _disc_path_exists(world: World, radius: float = 0.6) -> bool:
    """An inscribed-disc check: the start and goal cells connected in the colliders grown by ``radius``."""
    occ = rasterize_colliders(world, 0.05, extent=world.extent(), margin=radius, coverage="center")
    labels, _ = ndimage.label(~occ.occupied)
    g = world.spec.goals["g"]
    (i0, j0), (i1, j1) = occ.world_to_cell(np.array([[0.0, 0.0], [g.x, g.y]]))
    return labels[i0, j0] != 0 and labels[i0, j0] == labels[i1, j1]


def _l_corridor(width: float) -> World:
    """A corridor of ``width`` along +x from the start, then a right-angle turn left into one along +y."""
    h = width / 2
    inner = 10.0 - width
    return _world(
        [
            _wall(0, -3, 10, -h - 1, -h),
            _wall(1, 10, 11, -h - 1, 12),
            _wall(2, -3, inner, h, h + 1),
            _wall(3, inner - 1, inner, h, 12),
            _wall(4, -3, -2, -h, h),
        ],
        goal=(10 - h, 9.0),
    )


def _straight_corridor(width: float) -> World:
    h = width / 2
    return _world(
        [_wall(0, -3, 13, -h - 1, -h), _wall(1, -3, 13, h, h + 1), _wall(2, -3, -2, -h, h)], (11.0, 0.0)
    )


def test_a_wall_without_a_gap_is_infeasible_and_one_with_a_gap_is_not():
    closed = _world([_wall(0, 5, 6, -6, 13)], goal=(10.0, 0.0))
    gap = _world([_wall(0, 5, 6, -6, -1.5), _wall(1, 5, 6, 1.5, 13)], goal=(10.0, 0.0))
    r = check_feasible(closed)
    assert r.start_free and r.reachable == {"g": False} and not r.feasible
    assert check_feasible(gap).feasible


def test_the_footprint_cannot_turn_where_the_inscribed_disc_passes():
    # A 1.5 m corridor turning 90 deg: the 1.2 m wide disc passes, and the 1.9 x 1.2 m rectangle drives
    # each leg straight, but no planar motion turns it: the longest 1.2 m wide rectangle that fits round a
    # right-angle corner of two 1.5 m corridors is 2 (sqrt(2) 1.5 - 1.2) = 1.84 m.
    tight = _l_corridor(1.5)
    assert _disc_path_exists(tight)
    assert not check_feasible(tight, FeasibilityConfig(allow_reverse=True)).feasible
    assert check_feasible(_straight_corridor(1.5)).feasible
    assert check_feasible(_l_corridor(3.0)).feasible


def _crown_row(branch: float) -> World:
    """Trunk-less firs across the arena at x = 6, crowns overlapping, lowest branch ``branch`` m up."""
    trees = [
        {
            "kind": "tree",
            "id": f"t{k}",
            "x": 6.0,
            "y": float(y),
            "trunk_radius": 0.0,
            "trunk_collider": False,
            "crown_radius": 1.2,
            "lowest_branch_z": branch,
            "top_z": 8.0,
        }
        for k, y in enumerate(np.arange(-6.0, 13.5, 1.5))
    ]
    return _world(trees, goal=(11.0, 0.0))


def test_crowns_block_only_below_the_body():
    assert not check_feasible(_crown_row(0.5)).feasible  # branches at 0.5 m: the 1.2 m body hits them
    assert check_feasible(_crown_row(2.0)).feasible  # driven under
    assert not check_feasible(_crown_row(2.0), FeasibilityConfig(robot=RobotModel(body_height=2.5))).feasible


def _ridge(slope_deg: float) -> World:
    """A ridge 2 m high across the arena at x = 6 with flanks of ``slope_deg``."""
    res = 0.25
    xs = np.arange(-4.0, 14.0 + 1e-9, res)
    ys = np.arange(-6.0, 6.0 + 1e-9, res)
    rise = np.tan(np.radians(slope_deg))
    profile = np.clip(2.0 - np.abs(xs - 6.0) * rise, 0.0, None)
    heights = np.tile(profile, (len(ys), 1)).astype(np.float32)
    spec = WorldSpec.model_validate(
        {
            "name": "ridge",
            "terrain": {
                "kind": "heightfield",
                "file": "unused.npy",
                "origin": [-4.0, -6.0],
                "resolution": res,
            },
            "goals": {"g": {"x": 12.0, "y": 0.0}},
        }
    )
    return World(spec=spec, path=None, heights=heights)


def test_terrain_steeper_than_the_limit_is_impassable():
    assert check_feasible(_ridge(20.0)).feasible
    assert not check_feasible(_ridge(40.0)).feasible
    assert not check_feasible(_ridge(20.0), FeasibilityConfig(robot=RobotModel(max_slope_deg=15.0))).feasible


def _dead_end(width: float) -> World:
    """The robot starts in a corridor of ``width`` facing its closed end; the goal is behind it, in the
    open."""
    h = width / 2
    walls = [_wall(0, -2, 6, -h - 1, -h), _wall(1, -2, 6, h, h + 1), _wall(2, 6, 7, -h - 1, h + 1)]
    return _world(walls, goal=(-9.0, 0.0), extent=(-13.0, 8.0, -8.0, 8.0))


def test_reversing_only_where_allowed_and_rotation_only_where_the_disc_is_free():
    narrow = _dead_end(1.6)  # no room to rotate (the circumscribed disc is 2.25 m wide), nor to turn
    assert not check_feasible(narrow).feasible
    assert check_feasible(narrow, FeasibilityConfig(allow_reverse=True)).feasible
    assert check_feasible(_dead_end(3.2)).feasible  # wide enough to rotate in place


def test_a_start_in_collision_is_reported():
    r = check_feasible(_world([_wall(0, -1, 1, -1, 1)], goal=(10.0, 0.0)))
    assert not r.start_free and not r.feasible


def test_the_tilt_is_the_simulators():
    from stack.sim.robot import terrain_pose
    from stack.worlds.generate.feasibility import _tilt_deg
    from stack.worlds.generate.terrain import Arena, rolling

    heights = rolling(Arena(), np.random.default_rng(3), amplitude=1.5, wavelength=8.0)
    spec = WorldSpec.model_validate(
        {
            "name": "h",
            "terrain": {"kind": "heightfield", "file": "-", "origin": [-6.0, -15.0], "resolution": 0.25},
        }
    )
    world = World(spec=spec, path=None, heights=heights)
    rng = np.random.default_rng(0)
    xs, ys, yaws = rng.uniform(-4, 50, 200), rng.uniform(-13, 13, 200), rng.uniform(-np.pi, np.pi, 200)
    cfg = FeasibilityConfig()
    ours = np.array(
        [_tilt_deg(world, np.array(x), np.array(y), w, cfg) for x, y, w in zip(xs, ys, yaws, strict=True)]
    )
    sim = np.degrees(
        [terrain_pose(world, x, y, w, RobotModel()).tilt for x, y, w in zip(xs, ys, yaws, strict=True)]
    )
    assert ours.max() > 30.0  # the sample includes poses the simulator refuses
    np.testing.assert_allclose(ours, sim, atol=0.05)


def test_an_off_centre_footprint_is_placed_the_right_way_round():
    wall = [_wall(0, 1.5, 2.5, -6, 13)]
    world = _world(wall, goal=(-2.0, 0.0))
    assert check_feasible(world).start_free  # the centred 1.9 m rectangle ends 0.95 m ahead
    # base_link 0.1 m from the rear (front) edge; wheel contacts within the footprint
    ahead = FeasibilityConfig(
        robot=RobotModel(footprint=((-0.1, -0.6), (1.8, -0.6), (1.8, 0.6), (-0.1, 0.6)), wheel_base=0.2)
    )
    behind = FeasibilityConfig(
        robot=RobotModel(footprint=((-1.8, -0.6), (0.1, -0.6), (0.1, 0.6), (-1.8, 0.6)), wheel_base=0.2)
    )
    assert not check_feasible(world, ahead).start_free  # reaches 1.8 m ahead, into the wall
    assert check_feasible(world, behind).start_free
