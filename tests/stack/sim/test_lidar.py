"""LiDAR: ranges against analytic geometry, labels, and high grass as a penetrable volume."""

from __future__ import annotations

import numpy as np

from stack.core import SemanticClass, transform_points
from stack.sim import LidarConfig, SimConfig, Simulator, lidar_directions


def _cube_ahead(world_factory, distance: float = 5.0):
    """A 2 m cube whose front face is ``distance`` ahead of the LiDAR (at x = 0 in odom)."""
    cube = {"kind": "cube", "id": "target", "x": distance + 1.0, "y": 0.0, "z": 1.0, "size": [2.0, 2.0, 2.0]}
    return world_factory([cube])


def test_pattern_is_the_documented_dome() -> None:
    d = lidar_directions(LidarConfig())
    assert d.shape == (128 * 512, 3) and d.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-6)
    el = np.rad2deg(np.arcsin(d[:, 2]))
    assert abs(el.min() + 60.0) < 1e-3 and abs(el.max() - 30.0) < 1e-3
    np.testing.assert_allclose(d[0], [np.cos(np.deg2rad(-60)), 0.0, np.sin(np.deg2rad(-60))], atol=1e-6)


def test_ray_hits_cube_five_metres_ahead(world_factory) -> None:
    world = _cube_ahead(world_factory)
    cfg = SimConfig(lidar=LidarConfig(range_noise_std=0.0))
    sim = Simulator(world, cfg)
    scan = sim.lidar_scan()
    assert scan.points.dtype == np.float32 and scan.labels.dtype == np.uint8
    p = scan.points
    forward = np.flatnonzero((np.abs(p[:, 1]) < 0.05) & (p[:, 0] > 0))
    k = forward[np.argmin(np.abs(np.arctan2(p[forward, 2], p[forward, 0])))]
    assert scan.labels[k] == SemanticClass.CUBE
    assert abs(p[k, 0] - 5.0) < 0.02
    # every cube return lies on the cube's faces (front face at x = 5 in the sensor frame)
    cube = p[scan.labels == SemanticClass.CUBE]
    assert len(cube) > 50
    assert np.all(cube[:, 0] > 5.0 - 1e-3)
    front = np.abs(cube[:, 0] - 5.0) < 1e-3
    assert front.mean() > 0.5


def test_noisy_ranges_and_sensor_pose(world_factory) -> None:
    world = _cube_ahead(world_factory)
    sim = Simulator(world)  # default noise sigma 1 cm
    scan = sim.lidar_scan()
    T_odom_sensor = scan.sensor_pose.matrix()
    np.testing.assert_allclose(T_odom_sensor, sim.state.pose.matrix() @ sim.T_base_lidar, atol=1e-9)
    assert abs(T_odom_sensor[2, 3] - 1.01) < 1e-9
    odom = transform_points(T_odom_sensor, scan.points.astype(float))
    ground = odom[scan.labels == SemanticClass.TERRAIN]
    assert abs(np.median(ground[:, 2])) < 0.005 and np.std(ground[:, 2]) < 0.03
    front = scan.points[(scan.labels == SemanticClass.CUBE) & (np.abs(scan.points[:, 1]) < 0.9)]
    assert abs(np.median(front[:, 0]) - 5.0) < 0.02
    # the lowest ring reaches the ground just outside the sensor's axis: the robot's surroundings are seen
    r_xy = np.hypot(ground[:, 0], ground[:, 1])
    assert r_xy.min() < 0.7


def test_grass_returns_scatter_inside_and_some_rays_pass(world_factory) -> None:
    patch = {"id": "tall", "x": 6.0, "y": 0.0, "size": [4.0, 4.0], "height": 1.5}
    sim = Simulator(world_factory(grass=[patch]))
    scan = sim.lidar_scan()
    odom = transform_points(scan.sensor_pose.matrix(), scan.points.astype(float))
    grass = odom[scan.labels == SemanticClass.GRASS]
    assert len(grass) > 100
    assert np.all((grass[:, 0] > 3.95) & (grass[:, 0] < 8.05) & (np.abs(grass[:, 1]) < 2.05))
    assert np.all((grass[:, 2] > -0.05) & (grass[:, 2] < 1.55))
    assert np.std(grass[:, 0]) > 0.4  # scattered through the volume, not on its surface
    behind = odom[(scan.labels == SemanticClass.TERRAIN) & (odom[:, 0] > 4.2) & (np.abs(odom[:, 1]) < 1.8)]
    assert len(behind) > 10  # some rays reach the ground inside / behind the grass
    # with no grass return rate the patch is invisible
    cfg = SimConfig.model_validate({"grass": {"lidar_return_per_m": 0.0}})
    clear = Simulator(world_factory(grass=[patch]), cfg).lidar_scan()
    assert not np.any(clear.labels == SemanticClass.GRASS)


def test_dropout_and_range_limits(world_factory) -> None:
    world = _cube_ahead(world_factory)
    full = Simulator(world, SimConfig(lidar=LidarConfig(range_noise_std=0.0))).lidar_scan()
    cfg = SimConfig(lidar=LidarConfig(range_noise_std=0.0, dropout_prob=0.5, max_range=20.0))
    sparse = Simulator(world, cfg).lidar_scan()
    r = np.linalg.norm(sparse.points, axis=1)
    assert r.max() <= 20.0 and r.min() >= 0.5
    near_full = np.sum(np.linalg.norm(full.points, axis=1) <= 20.0)
    assert 0.4 * near_full < len(sparse.points) < 0.6 * near_full
