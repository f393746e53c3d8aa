"""Robot: kinematic limits, collisions, grass, terrain following, slope limit and IMU truth."""

from __future__ import annotations

import numpy as np
import pytest

from stack.core import Pose2D, RobotModel
from stack.sim import DriveConfig, Simulator
from stack.worlds import load_world, parse_world

CUBE = {"kind": "cube", "id": "the_cube", "x": 5.0, "y": 0.0, "z": 0.5, "size": [1.0, 1.0, 1.0]}


def _drive(sim: Simulator, v: float, omega: float, seconds: float, dt: float = 0.1) -> None:
    for _ in range(int(round(seconds / dt))):
        sim.step(v, omega, dt)


def test_velocity_and_acceleration_limits(world_factory) -> None:
    sim = Simulator(world_factory())
    sim.step(10.0, 5.0, 0.1)
    assert 0.0 < sim.state.v <= 2.0 * 0.1 + 1e-9  # acc_lim_v = 2 m/s^2
    assert 0.0 < sim.state.omega <= 2.0 * 0.1 + 1e-9
    _drive(sim, 10.0, 5.0, 5.0)
    cfg = DriveConfig()
    assert sim.state.v == pytest.approx(cfg.max_v, abs=1e-3)
    assert sim.state.omega == pytest.approx(cfg.max_omega, abs=1e-3)
    sim.reset()
    _drive(sim, -3.0, 0.0, 3.0)
    assert sim.state.v == pytest.approx(-cfg.max_v_backwards, abs=1e-3)
    assert sim.state.pose.x < -0.5


def test_straight_and_circular_motion(world_factory) -> None:
    sim = Simulator(world_factory())
    _drive(sim, 1.0, 0.0, 4.0)
    assert sim.state.pose.y == pytest.approx(0.0, abs=1e-9)
    assert 3.0 < sim.state.pose.x < 4.0  # first-order lag and acceleration limit cost a little distance
    sim.reset(Pose2D(0.0, 0.0, 0.0))
    _drive(sim, 1.0, 0.5, 10.0)
    xy = []
    for _ in range(126):  # one revolution at steady state: a circle of radius v / omega = 2 m
        sim.step(1.0, 0.5, 0.1)
        xy.append((sim.state.pose.x, sim.state.pose.y))
    xy = np.array(xy)
    radius = np.linalg.norm(xy - xy.mean(axis=0), axis=1)
    np.testing.assert_allclose(radius, 2.0, atol=0.02)


def test_collides_with_cube_and_stops(world_factory) -> None:
    sim = Simulator(world_factory([CUBE]))
    _drive(sim, 1.0, 0.0, 10.0)
    c = sim.collision
    assert c is not None and c.obstacle_id == "the_cube"
    assert 0.0 < c.t < 10.0
    # the front edge (x + 0.95) reached the cube's face at x = 4.5
    assert c.position[0] + 0.95 == pytest.approx(4.5, abs=0.05)
    assert sim.state.v == 0.0 and sim.state.pose.x + 0.95 < 4.5
    x = sim.state.pose.x
    _drive(sim, 1.0, 0.0, 1.0)
    assert sim.state.pose.x == x  # stays stopped after a collision
    sim.reset()
    assert sim.collision is None and sim.state.pose.x == 0.0


def test_obstacles_beside_or_above_do_not_collide(world_factory) -> None:
    beside = {**CUBE, "id": "beside", "y": 1.2}  # footprint half width 0.6 + cube half 0.5 < 1.2
    above = {**CUBE, "id": "above", "z": 2.0}  # bottom at 1.5 m: above the 1.2 m body
    sim = Simulator(world_factory([beside, above]))
    _drive(sim, 1.0, 0.0, 10.0)
    assert sim.collision is None and sim.state.pose.x > 6.0


def test_trunk_and_rock_collide_but_crowns_and_grass_do_not(world_factory) -> None:
    tree = {
        "kind": "tree",
        "id": "fir",
        "x": 5.0,
        "y": 0.3,
        "trunk_radius": 0.15,
        "crown_radius": 2.0,
        "lowest_branch_z": 0.5,
        "top_z": 6.0,
    }
    crown_only = {**tree, "id": "no_trunk", "x": 5.0, "y": 10.0, "trunk_radius": 0.0, "trunk_collider": False}
    rock = {
        "kind": "rock",
        "id": "boulder",
        "footprint": [[4.6, 9.0], [5.6, 9.2], [5.3, 9.9]],
        "height_above_ground": 1.0,
    }
    grass = {"id": "meadow", "x": 5.0, "y": -10.0, "size": [4.0, 4.0], "height": 1.5}
    world = world_factory([tree, crown_only, rock], grass=[grass])
    sim = Simulator(world)
    _drive(sim, 1.0, 0.0, 10.0)
    assert sim.collision is not None and sim.collision.obstacle_id == "fir"
    sim.reset(Pose2D(0.0, -10.0, 0.0))
    _drive(sim, 2.0, 0.0, 8.0)
    assert sim.collision is None and sim.state.pose.x > 9.0  # drove through the grass
    sim.reset(Pose2D(0.0, 10.3, 0.0))
    _drive(sim, 1.0, 0.0, 10.0)
    assert (
        sim.collision is not None and sim.collision.obstacle_id == "boulder"
    )  # under the crown, into the rock


def test_terrain_following_keeps_wheels_on_hard_heightfield() -> None:
    world = load_world("hard")
    sim = Simulator(world, robot=RobotModel(max_slope_deg=60.0))
    zs, pitches = [], []
    for k in range(120):
        sim.step(2.0, 0.25 * np.sin(0.05 * k), 0.1)
        if sim.collision is not None:
            break
        contacts = sim.wheel_contacts
        ground = world.ground_height(contacts[:, 0], contacts[:, 1])
        assert np.max(np.abs(contacts[:, 2] - ground)) < 0.04
        p = sim.state.pose
        # base_link stays 0.46 m above its contact plane
        assert p.z - np.mean(contacts[:, 2]) == pytest.approx(
            0.46 * np.cos(np.hypot(p.roll, p.pitch)), abs=0.01
        )
        zs.append(p.z)
        pitches.append(p.pitch)
    assert len(zs) > 30
    assert np.ptp(zs) > 0.1 and np.max(np.abs(pitches)) > 0.02  # the terrain really is uneven


def test_slope_above_limit_is_impassable(tmp_path) -> None:
    heights = np.zeros((40, 80), dtype=np.float32)
    x = np.arange(80) * 0.25 - 5.0
    heights[:] = np.where(x > 5.0, (x - 5.0) * np.tan(np.deg2rad(45.0)), 0.0)[None, :]
    np.save(tmp_path / "ramp.npy", heights)
    data = {
        "name": "ramp",
        "terrain": {"kind": "heightfield", "file": "ramp.npy", "origin": [-5.0, -5.0], "resolution": 0.25},
    }
    world = parse_world(data, base_dir=tmp_path)
    sim = Simulator(world, robot=RobotModel(max_slope_deg=30.0))
    _drive(sim, 1.0, 0.0, 15.0)
    assert sim.slope_impassable and sim.collision is None
    assert 3.0 < sim.state.pose.x < 5.5 and sim.state.v == 0.0


def test_imu_truth_at_rest_and_turning(world_factory) -> None:
    sim = Simulator(world_factory())
    sim.step(0.0, 0.0, 0.1)
    imu = sim.imu_truth()
    np.testing.assert_allclose(imu.linear_acceleration, [0.0, 0.0, 9.81], atol=1e-9)
    _drive(sim, 1.0, 0.5, 10.0)
    imu = sim.imu_truth()
    assert imu.angular_velocity[2] == pytest.approx(0.5, abs=1e-3)
    assert np.linalg.norm(imu.velocity[:2]) == pytest.approx(1.0, abs=1e-3)
    # centripetal acceleration v * omega towards +y (left) in base_link
    assert imu.linear_acceleration[1] == pytest.approx(0.5, abs=0.02)
