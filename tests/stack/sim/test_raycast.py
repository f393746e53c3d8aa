"""The packet ray caster against embreex's single-ray Embree path: the same triangles and distances, bit for
bit, on the paper worlds' scenes."""

from __future__ import annotations

import numpy as np
import pytest
from embreex.mesh_construction import TriangleMesh
from embreex.rtcore_scene import EmbreeScene

from stack.core import Pose3D
from stack.sim import LidarConfig, Scene, lidar_directions
from stack.sim.raycast import TriangleScene
from stack.sim.scene import rotate_directions
from stack.worlds import load_world


def _reference(scene: Scene, origins: np.ndarray, dirs: np.ndarray, max_range: float):
    """embreex's one-ray-per-call trace of the same mesh (what Scene used before the packet loop)."""
    ref = EmbreeScene()
    TriangleMesh(ref, scene.vertices, scene.faces)
    o = np.ascontiguousarray(np.broadcast_to(origins, dirs.shape), dtype=np.float32)
    res = ref.run(o, dirs, dists=np.full(len(dirs), max_range, dtype=np.float32), output=1)
    dist = res["tfar"].copy()
    dist[res["primID"] < 0] = np.inf
    return dist, res["primID"]


def _random_rays(scene: Scene, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = scene.vertices.min(axis=0), scene.vertices.max(axis=0)
    origins = rng.uniform(lo, hi, (n, 3)).astype(np.float32)
    origins[:, 2] = rng.uniform(lo[2], hi[2] + 3.0, n)
    dirs = rng.normal(size=(n, 3))
    dirs[: n // 2, 2] = -np.abs(dirs[: n // 2, 2]) * 0.2  # many grazing rays over the terrain
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    return origins, np.ascontiguousarray(dirs, dtype=np.float32)


@pytest.mark.parametrize("name", ["medium", "hard"])
def test_packet_cast_matches_single_ray_embree_to_the_bit(name: str) -> None:
    scene = Scene(load_world(name), threads=1)
    rng = np.random.default_rng(5)
    origins, dirs = _random_rays(scene, rng, 20011)  # not a multiple of 16: a partial last packet
    dist, tri = scene.solid_cast(origins, dirs, 60.0)
    ref_dist, ref_tri = _reference(scene, origins, dirs, 60.0)
    assert (tri >= 0).sum() > 5000 and (tri < 0).sum() > 1000
    np.testing.assert_array_equal(tri, ref_tri)
    np.testing.assert_array_equal(dist.view(np.uint32), ref_dist.view(np.uint32))


def test_shared_origin_lidar_sweep_matches_single_ray_embree_and_threads_agree() -> None:
    world = load_world("hard")
    cfg = LidarConfig()
    soa = np.ascontiguousarray(lidar_directions(cfg).T)
    T = Pose3D(3.0, -2.0, float(world.ground_height(3.0, -2.0)) + 1.0, 0.05, -0.08, 0.7).matrix()
    dirs = rotate_directions(soa, T[:3, :3])
    origin = T[:3, 3].astype(np.float32)
    one = Scene(world, threads=1).solid_cast(origin, dirs, cfg.max_range)
    two = Scene(world, threads=2).solid_cast(origin, dirs, cfg.max_range)
    ref_dist, ref_tri = _reference(Scene(world, threads=1), origin, dirs, cfg.max_range)
    for dist, tri in (one, two):
        np.testing.assert_array_equal(tri, ref_tri)
        np.testing.assert_array_equal(dist.view(np.uint32), ref_dist.view(np.uint32))


def test_intersect_refuses_mismatched_lengths() -> None:
    scene = Scene(load_world("easy"), threads=1)
    tracer = TriangleScene(scene.vertices, scene.faces)
    dirs = np.zeros((4, 3), dtype=np.float32)
    with pytest.raises(ValueError, match="origins"):
        tracer.intersect(np.zeros((3, 3), np.float32), dirs, np.ones(4, np.float32), np.empty(4, np.int32))
