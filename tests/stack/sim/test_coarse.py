"""Coarse-to-fine camera bookkeeping: the compiled loops give the numpy path's images bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from stack.core import Pose2D
from stack.sim import Simulator, coarse


@pytest.mark.parametrize(("h", "w"), [(6, 8), (7, 9), (5, 4)])
def test_spread_matches_numpy_for_even_and_odd_sizes(h: int, w: int) -> None:
    rng = np.random.default_rng(h * w)
    shape = ((h + 1) // 2, (w + 1) // 2)
    tc = rng.integers(-1, 2, shape).astype(np.int32)  # few ids: many equal neighbours
    dc = rng.random(shape).astype(np.float32)
    tri_c, dist_c = coarse.spread(tc, dc, h, w)
    tri_n, dist_n = coarse.spread(tc, dc, h, w, compiled=False)
    np.testing.assert_array_equal(tri_c, tri_n)
    np.testing.assert_array_equal(dist_c, dist_n)
    assert (tri_n == coarse.UNKNOWN).any() and (tri_n >= 0).any()


def test_fill_matches_numpy_on_a_frame(world_factory) -> None:
    rock = {
        "kind": "rock",
        "id": "r",
        "footprint": [[5, 0], [7, 0], [7, 2], [5, 2]],
        "height_above_ground": 1.5,
    }
    sim = Simulator(world_factory([rock]))
    sim.reset(Pose2D(0.0, 0.0, 0.1))
    cam, scene = sim._camera, sim.scene  # noqa: SLF001 - the renderer's own inputs
    T = sim.state.pose.matrix() @ sim.T_base_camera
    origin = T[:3, 3].astype(np.float32)
    ws = T[:3, :3].astype(np.float32) @ cam._soa  # noqa: SLF001
    dist, tri = cam._solid_image(scene, origin, ws)  # noqa: SLF001
    traced = np.zeros(len(tri), dtype=bool)
    traced[::3] = True
    a, b = dist.copy(), dist.copy()
    coarse.fill(a, tri, traced, origin, ws, planes=scene.tri_plane)
    coarse.fill(b, tri, traced, origin, ws, planes=scene.tri_plane, compiled=False)
    np.testing.assert_array_equal(a, b)
    hit = tri >= 0
    assert hit.mean() > 0.3
    np.testing.assert_allclose(a[hit], dist[hit], rtol=1e-4)  # the planes of the triangles Embree hit
