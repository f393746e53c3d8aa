"""A click in the 3D view goes through NavStack.set_goal's validation: a bad point is refused and shown."""

from __future__ import annotations

import numpy as np

from app.viewer import Viewer
from stack.config import load_preset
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
