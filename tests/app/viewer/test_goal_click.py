"""A click in the 3D view goes through NavStack.set_goal's validation: a bad point is refused and shown."""

from __future__ import annotations

import numpy as np
import pytest

from app.viewer import Viewer
from app.viewer.scene import TerrainGrid, ray_terrain_hit
from stack.config import load_preset
from stack.core import Costmap
from stack.runtime import NavStack
from tests.app.fakes import fake_stages


def test_nan_and_out_of_map_clicks_are_refused_and_reported():
    config = load_preset("sim-tuned")
    nav = NavStack(config, runner="stepped", stages=fake_stages(config))
    viewer = Viewer(nav, port=0, hz=20.0)
    try:
        viewer.start()
        viewer._click(np.array([np.nan, 0.0, 10.0]), np.array([0.0, 0.0, -1.0]))
        assert nav.current_goal() is None
        assert "goal refused" in viewer.panel.error.content and "x" in viewer.panel.error.content
        viewer._click(np.array([400.0, 0.0, 10.0]), np.array([0.0, 0.0, -1.0]))
        assert nav.current_goal() is None and "outside the global map" in viewer.panel.error.content
        viewer._click(np.array([4.0, -2.0, 10.0]), np.array([0.0, 0.0, -1.0]))
        assert (nav.current_goal().x, nav.current_goal().y) == (4.0, -2.0)
    finally:
        viewer.stop()


def _hill_grid(height: float = 1.5) -> TerrainGrid:
    """A 20 m x 20 m map (0.5 m cells) around the origin: flat at 0, a plateau at ``height`` for x >= 5."""
    data = np.zeros((40, 40), dtype=np.uint8)
    grid = Costmap(t=0.0, frame="odom", data=data, resolution=0.5, origin=(-10.0, -10.0))
    x = -10.0 + (np.arange(40) + 0.5) * 0.5
    heights = np.where(x[None, :] >= 5.0, height, 0.0) * np.ones((40, 1))
    heights[:, :4] = np.nan  # an unknown strip on the west edge
    return TerrainGrid(grid, heights)


def test_a_click_ray_stops_on_the_terrain_not_on_a_flat_plane():
    # from 10 m up at the origin, looking down at 45 deg towards +x: the z = 0 plane is met at x = 10, the
    # plateau's 1.5 m top first, at x = 8.5
    hit = ray_terrain_hit(np.array([0.0, 0.0, 10.0]), np.array([1.0, 0.0, -1.0]), _hill_grid(), 0.0)
    assert hit is not None
    assert hit[0] == pytest.approx(8.5, abs=0.06) and hit[2] == pytest.approx(1.5, abs=0.06)
    flat = ray_terrain_hit(np.array([0.0, 0.0, 10.0]), np.array([1.0, 0.0, -1.0]), None, 0.0)
    assert flat[0] == pytest.approx(10.0, abs=0.06)


def test_unknown_cells_and_the_world_beyond_the_map_use_the_plane_under_the_robot():
    grid = _hill_grid()
    west = ray_terrain_hit(np.array([-9.0, 0.0, 3.0]), np.array([0.0, 0.0, -1.0]), grid, -0.5)
    assert west[2] == pytest.approx(-0.5, abs=0.06)  # an unknown cell: the plane
    beyond = ray_terrain_hit(np.array([30.0, 0.0, 3.0]), np.array([0.0, 0.0, -1.0]), grid, -0.5)
    assert beyond[2] == pytest.approx(-0.5, abs=0.06)
    upwards = np.array([1.0, 0.0, 0.2])
    assert ray_terrain_hit(np.array([0.0, 0.0, 3.0]), upwards, grid, 0.0) is None
    assert ray_terrain_hit(np.array([np.nan, 0.0, 3.0]), np.array([0.0, 0.0, -1.0]), grid, 0.0) is None
