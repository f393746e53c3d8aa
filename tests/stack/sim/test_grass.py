"""Grass volumes: the sensors' candidate windows never drop a ray that crosses a grass box."""

from __future__ import annotations

import numpy as np
import pytest

from stack.core import Pose2D
from stack.sim import Simulator
from stack.sim.grass import GrassVolumes, grass_returns
from stack.worlds import GrassPatch, load_world


@pytest.fixture(scope="module")
def hard_sim() -> Simulator:
    return Simulator(load_world("hard"))


def _crossing(
    volumes: GrassVolumes, g: int, origin: np.ndarray, dirs: np.ndarray, max_range: float
) -> np.ndarray:
    t_in, t_out = volumes.slab(g, origin, dirs.astype(float))
    return np.flatnonzero((np.maximum(t_in, 0.0) < t_out) & (t_in < max_range))


@pytest.mark.parametrize("start", [Pose2D(4.0, -3.0, -0.4), Pose2D(7.0, -4.0, 2.0)])
def test_sensor_windows_contain_every_crossing_ray(hard_sim: Simulator, start: Pose2D) -> None:
    sim = hard_sim
    sim.reset(start)
    volumes = sim.scene.grass
    T_lidar = sim.T_odom_base @ sim.T_base_lidar
    lidar = sim._lidar
    dirs = (lidar.directions.astype(float) @ T_lidar[:3, :3].T).astype(np.float32)
    windows = lidar.grass_rays(sim.scene, T_lidar)
    T_cam = sim.T_odom_base @ sim.T_base_camera
    cam = sim._camera
    sample = np.arange(0, len(cam.directions), 7)  # a subset of the pixels keeps the test quick
    cdirs = (cam.directions[sample].astype(float) @ T_cam[:3, :3].T).astype(np.float32)
    cwindows = cam.grass_rays(sim.scene, T_cam)
    crossed = 0
    for g in range(volumes.count):
        need = _crossing(volumes, g, T_lidar[:3, 3], dirs, sim.config.lidar.max_range)
        assert np.setdiff1d(need, windows[g]).size == 0
        cneed = sample[_crossing(volumes, g, T_cam[:3, 3], cdirs, sim.config.camera.max_range)]
        assert np.setdiff1d(cneed, cwindows[g]).size == 0
        crossed += len(need) + len(cneed)
    assert crossed > 0


def test_return_depths_follow_the_exponential_free_path() -> None:
    patch = GrassPatch(id="g", x=0.0, y=0.0, size=(100.0, 100.0), height=50.0)
    volumes = GrassVolumes.from_patches([patch], lambda x, y: np.zeros_like(x), bottom_margin=0.0)
    n = 20000
    dirs = np.tile(np.array([[1.0, 0.0, 0.0]], dtype=np.float32), (n, 1))
    dist, index = grass_returns(
        volumes, np.array([0.0, 0.0, 1.0]), dirs, np.full(n, 10.0), rate=0.5, rng=np.random.default_rng(0)
    )
    hit = index >= 0
    assert hit.mean() == pytest.approx(1.0 - np.exp(-0.5 * 10.0), abs=0.01)  # survive 10 m: exp(-5)
    assert np.mean(dist[hit]) < 2.0 + 0.1  # mean free path 2 m, truncated at 10 m


def test_camera_window_of_a_box_across_the_camera_plane_is_clipped_and_complete(hard_sim: Simulator) -> None:
    """Boxes beside the camera (corners behind and in front of it) get the bounds of their front part,
    not the whole image, and still hold every pixel whose ray crosses them."""
    sim = hard_sim
    volumes = sim.scene.grass
    cam = sim._camera
    rng = np.random.default_rng(3)
    clipped = 0
    for g in range(volumes.count):
        for _ in range(3):
            r, a = rng.uniform(1.0, 2.5), rng.uniform(-np.pi, np.pi)
            x, y = volumes.centre[g, :2] + r * np.array([np.cos(a), np.sin(a)])
            sim.reset(Pose2D(float(x), float(y), float(a + np.pi / 2)))  # looking along the box's side
            T_cam = sim.T_odom_base @ sim.T_base_camera
            z = ((volumes.corners(g) - T_cam[:3, 3]) @ T_cam[:3, :3])[:, 2]
            if not (z.min() < 0.0 < z.max()) or volumes.distance_to(g, T_cam[:3, 3]) < 0.05:
                continue
            window = cam.grass_rays(sim.scene, T_cam)[g]
            dirs = (cam.directions.astype(float) @ T_cam[:3, :3].T).astype(np.float32)
            need = _crossing(volumes, g, T_cam[:3, 3], dirs, sim.config.camera.max_range)
            assert np.setdiff1d(need, window).size == 0
            clipped += len(window) < 0.5 * len(cam.directions)
    assert clipped >= 5


def test_camera_inside_a_grass_box_takes_every_pixel(hard_sim: Simulator) -> None:
    sim = hard_sim
    volumes = sim.scene.grass
    g = int(np.argmax(volumes.half[:, 0]))  # a long box: the camera, 0.85 m ahead of the centre, stays in it
    yaw = float(np.arctan2(volumes.sin[g], volumes.cos[g]))
    sim.reset(Pose2D(float(volumes.centre[g, 0]), float(volumes.centre[g, 1]), yaw))
    T_cam = sim.T_odom_base @ sim.T_base_camera
    assert volumes.distance_to(g, T_cam[:3, 3]) == 0.0
    assert len(sim._camera.grass_rays(sim.scene, T_cam)[g]) == len(sim._camera.directions)


def test_front_part_of_a_unit_box_cut_by_the_near_plane() -> None:
    from stack.sim.camera import front_part

    sx, sy, sz = np.meshgrid([-1.0, 1.0], [-1.0, 1.0], [-1.0, 1.0], indexing="ij")
    corners = np.stack([sx.ravel(), sy.ravel(), sz.ravel()], axis=1)  # the ordering of GrassVolumes.corners
    part = front_part(corners, 0.5)
    assert len(part) == 8  # 4 corners at z = 1 and the 4 crossings of the z edges at z = 0.5
    np.testing.assert_allclose(np.sort(part[:, 2]), [0.5] * 4 + [1.0] * 4)
    np.testing.assert_allclose(np.abs(part[:, :2]), 1.0)
    assert len(front_part(corners, 2.0)) == 0
    assert len(front_part(corners, -2.0)) == 8


def test_compiled_crossings_equal_the_numpy_slab_bit_for_bit() -> None:
    from stack.sim import grass as grass_module

    volumes = GrassVolumes(
        centre=np.array([[2.0, 0.5, 0.4], [0.0, 0.0, 0.0]]),
        half=np.array([[1.0, 0.7, 0.6], [0.5, 0.5, 0.5]]),
        cos=np.cos([0.3, 0.0]),
        sin=np.sin([0.3, 0.0]),
    )
    rng = np.random.default_rng(5)
    dirs = rng.normal(size=(4000, 3))
    dirs[:200, 1:] = 0.0  # axis-aligned rays: divisions by zero, inf and NaN slab parameters
    dirs[200:400, 2] = 0.0
    dirs = (dirs / np.linalg.norm(dirs, axis=1, keepdims=True)).astype(np.float32)
    limit = rng.uniform(0.5, 6.0, len(dirs))
    limit[::50] = np.inf
    for origin in (np.zeros(3), np.array([2.0, 0.5, 1.0]), np.array([0.5, 0.0, 0.0])):  # inside, on a face
        for g in range(volumes.count):
            rays = np.arange(len(dirs))
            t_in, t_out = volumes.slab(g, origin, dirs.astype(float))
            t_in, t_out = np.maximum(t_in, 0.0), np.minimum(t_out, limit)
            crossing = t_in < t_out
            got = grass_module._crossings_shared(volumes, g, origin, dirs=dirs, limit=limit, rays=rays)
            np.testing.assert_array_equal(got[0], rays[crossing])
            assert got[1].tobytes() == t_in[crossing].tobytes()
            assert got[2].tobytes() == t_out[crossing].tobytes()
