"""Determinism: the same seed gives bit-identical scans, images and trajectories."""

from __future__ import annotations

import numpy as np

from stack.sim import LidarConfig, SimConfig, Simulator
from stack.worlds import load_world


def _episode(sim: Simulator) -> tuple[list, list, list]:
    poses, scans, images = [], [], []
    for k in range(20):
        sim.step(1.5, 0.3 * np.sin(0.3 * k), 0.1)
        poses.append(sim.state.pose)
        if k % 5 == 0:
            scan = sim.lidar_scan()
            scans.append((scan.points, scan.labels))
            frame = sim.camera_frame()
            images.append((frame.rgb, frame.depth, frame.labels))
    return poses, scans, images


def test_same_seed_same_outputs_different_seed_differs() -> None:
    world = load_world("hard")  # grass, heightfield, noise: every random path
    cfg = SimConfig(lidar=LidarConfig(dropout_prob=0.05))
    a = _episode(Simulator(world, cfg, seed=3))
    b = _episode(Simulator(world, cfg, seed=3))
    assert a[0] == b[0]
    for (pa, la), (pb, lb) in zip(a[1], b[1], strict=True):
        assert np.array_equal(pa, pb) and np.array_equal(la, lb)
    for ia, ib in zip(a[2], b[2], strict=True):
        assert all(np.array_equal(x, y) for x, y in zip(ia, ib, strict=True))
    c = Simulator(world, cfg, seed=4)
    c_scan = c.lidar_scan()
    a_scan = Simulator(world, cfg, seed=3).lidar_scan()
    assert c_scan.points.shape != a_scan.points.shape or not np.array_equal(c_scan.points, a_scan.points)


def test_reset_replays_the_episode() -> None:
    world = load_world("medium")
    sim = Simulator(world, seed=11)
    first = _episode(sim)
    sim.reset()
    second = _episode(sim)
    assert first[0] == second[0]
    assert all(np.array_equal(x[0], y[0]) for x, y in zip(first[1], second[1], strict=True))
