"""The Viser scene: built once over a running stack, panel generated from the config's tunables, controls
and ground clicks go through the same command surface as REST."""

from __future__ import annotations

import time

import numpy as np

from app.viewer import Viewer, height_colours
from stack.config import load_preset, tunables
from stack.runtime import NavStack
from tests.app.fakes import fake_stages


def test_panel_from_tunables_updates_and_click_goal():
    config = load_preset("sim-tuned")
    nav = NavStack(config, stages=fake_stages(config))
    nav.start()
    viewer = Viewer(nav, port=0, hz=20.0)
    try:
        viewer.start()
        panel = viewer.panel
        keys = {
            t.key
            for t in tunables(config)
            if t.key.split(".")[0] in ("perception", "ground", "mapping", "planning")
        }
        assert {"perception.mode", "ground.csf.rigidness", "mapping.costmap.inflation_radius"} <= set(
            panel.handles
        )
        assert set(panel.handles) <= keys
        assert panel.handles["perception.mode"].options == ("lidar", "mono")
        rig = panel.handles["ground.csf.rigidness"]
        assert rig.value == 6
        # a control change goes through patch_params (validated, versioned) ...
        v0 = nav.config_version
        panel._changed("ground.csf.rigidness", 2)
        assert nav.param("ground.csf.rigidness") == 2 and nav.config_version == v0 + 1
        # ... and a rejected value is shown, not applied
        panel._changed("ground.csf.rigidness", -5)
        assert nav.param("ground.csf.rigidness") == 2 and "ground.csf.rigidness" in panel.error.content
        # REST-side changes flow back into the controls
        nav.patch_params({"perception.mode": "mono"})
        panel.sync()
        assert panel.handles["perception.mode"].value == "mono"
        # a click ray from above, pointing down at (4, -2) on the ground (z = 0), becomes a goal
        viewer._click(np.array([4.0, -2.0, 10.0]), np.array([0.0, 0.0, -1.0]))
        goal = nav.current_goal()
        assert goal is not None and (goal.x, goal.y) == (4.0, -2.0)
        deadline = time.monotonic() + 10
        while viewer.h["goal_md"].content == "no goal" and time.monotonic() < deadline:
            time.sleep(0.05)
        assert "active" in viewer.h["goal_md"].content or "succeeded" in viewer.h["goal_md"].content
    finally:
        viewer.stop()
        nav.stop()


def test_height_colours():
    col = height_colours(np.array([0.0, 0.5, 2.0]), np.array([True, False, False]))
    assert col.dtype == np.uint8 and tuple(col[0]) == (60, 170, 70)
    assert col[2, 0] > col[2, 1]  # high obstacles are red
