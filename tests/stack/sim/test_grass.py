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
