"""Camera shading pass: the compiled loop gives the numpy path's image bit for bit."""

from __future__ import annotations

import numpy as np

from stack.core import Pose2D
from stack.sim import Simulator, shading
from stack.sim.camera import TEXTURE_CELL


def test_compiled_shading_is_bit_identical_to_numpy(world_factory) -> None:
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
    rows = np.where(tri < 0, cam._sky_row, tri).astype(np.int32)  # noqa: SLF001
    rows[::97] = cam._grass_row  # noqa: SLF001 - some grass pixels too
    tables = {"textured": cam._textured, "colour": cam._colour, "noise": cam._noise}  # noqa: SLF001
    kw = {"dz": cam.dz, "cell": TEXTURE_CELL, "contrast": 0.6, **tables}
    rgb_c, z_c = shading.shade(dist, rows, origin, ws, **kw)
    rgb_n, z_n = shading.shade(dist, rows, origin, ws, compiled=False, **kw)
    assert np.isfinite(dist).mean() > 0.3 and np.isinf(dist).any()  # ground, rock and sky in view
    assert len(np.unique(rgb_n[:, 1])) > 50  # textured, not a flat colour
    np.testing.assert_array_equal(rgb_c, rgb_n)
    np.testing.assert_array_equal(z_c, z_n)
