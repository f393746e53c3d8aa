"""The 3D view over the real stack: a LiDAR stack on the easy world in the stepped runner drives for a few
simulated seconds, then the viewer's update sends the robot pose, the point cloud, the costmap, the
elevation map and the plans to a recording stand-in of the viser server; what it sent must be the stack's
own data."""

from __future__ import annotations

from collections.abc import Callable
from contextlib import contextmanager
from typing import Any

import numpy as np
import pytest

from app.service.encoding import costmap_rgba
from app.viewer import Viewer
from app.viewer.scene import MAX_POINTS, height_colours
from stack.config import load_preset
from stack.runtime import NavStack


class _Handle:
    """A scene or GUI handle: keeps the constructor's keywords and every property the viewer sets."""

    def __init__(self, kind: str, name: Any, kwargs: dict[str, Any]) -> None:
        self.__dict__.update({"visible": True, "value": None, **kwargs, "kind": kind, "name": name})
        self.__dict__["assigned"] = []

    def __setattr__(self, key: str, value: Any) -> None:
        self.assigned.append(key)
        self.__dict__[key] = value

    def __getattr__(self, key: str) -> Callable:  # on_click, on_update, remove...: decorators or no-ops
        def method(*args: Any, **_: Any) -> Any:
            return args[0] if len(args) == 1 and callable(args[0]) else (lambda fn: fn)

        return method

    def __enter__(self) -> _Handle:
        return self

    def __exit__(self, *exc: object) -> None:
        return None


class _Api:
    """``server.scene`` / ``server.gui``: every ``add_*`` call returns a recorded handle."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self.added: dict[str, _Handle] = {}

    def __getattr__(self, method: str) -> Callable:
        def call(*args: Any, **kwargs: Any) -> Any:
            if method.startswith("add_"):
                name = args[0] if args and isinstance(args[0], str) else f"{method}#{len(self.added)}"
                handle = _Handle(method, name, kwargs)
                self.added[name] = handle
                return handle
            return args[0] if len(args) == 1 and callable(args[0]) else (lambda fn: fn)

        return call


class RecordingServer:
    """The part of ``viser.ViserServer`` the viewer uses, recording instead of sending."""

    def __init__(self) -> None:
        self.scene = _Api("scene")
        self.gui = _Api("gui")
        self.atomic_blocks = 0

    @contextmanager
    def atomic(self):
        self.atomic_blocks += 1
        yield


@pytest.fixture(scope="module")
def driven() -> tuple[NavStack, Viewer, RecordingServer]:
    nav = NavStack(load_preset("sim-tuned"), world="easy", runner="stepped", seed=0)
    nav.set_goal(12.0, 0.0)
    nav.runner.run_for(3.0)
    viewer = Viewer(nav)
    viewer.server = server = RecordingServer()
    viewer._build()
    viewer._update()
    return nav, viewer, server


def test_the_robot_pose_sent_is_the_stack_state(driven):
    nav, viewer, server = driven
    state = nav.runner.bus.latest("state")
    robot = server.scene.added["/robot"]
    assert robot is viewer.h["robot"] and server.atomic_blocks == 1
    assert robot.position == (state.pose.x, state.pose.y, state.pose.z)
    assert state.pose.x > 0.1  # it drove towards the goal
    assert robot.wxyz == pytest.approx((np.cos(state.pose.yaw / 2), 0.0, 0.0, np.sin(state.pose.yaw / 2)))


def test_the_cloud_sent_is_the_mapping_stage_points(driven):
    nav, _viewer, server = driven
    out = nav.runner.bus.latest("map").output
    pts = np.asarray(out.points, np.float32)
    step = max(1, len(pts) // MAX_POINTS)
    cloud = server.scene.added["/perception/cloud"]
    assert len(pts) > 1000 and {"points", "colors"} <= set(cloud.assigned)
    np.testing.assert_array_equal(cloud.points, pts[::step])
    # ground points of the stack's own segmentation are drawn green
    ground = np.asarray(out.ground_mask, bool)[::step]
    assert ground.any() and (~ground).any()
    assert np.all(cloud.colors[ground] == (60, 170, 70))
    assert not np.any(np.all(cloud.colors[~ground] == (60, 170, 70), axis=1))


def test_the_costmap_and_elevation_sent_are_the_stack_maps(driven):
    nav, viewer, server = driven
    snap = nav.runner.bus.latest("map")
    cm = snap.local
    ny, nx = cm.data.shape
    image = server.scene.added["/map/costmap"]
    np.testing.assert_array_equal(image.image, costmap_rgba(cm))
    state = nav.runner.bus.latest("state")
    z = float(state.pose.z) - 0.4
    assert image.position == pytest.approx(
        (cm.origin[0] + nx * cm.resolution / 2, cm.origin[1] + ny * cm.resolution / 2, z + 0.05)
    )
    assert (image.render_width, image.render_height) == (nx * cm.resolution, ny * cm.resolution)
    ground = np.asarray(snap.output.ground_height, np.float32)
    obstacle = np.nan_to_num(np.asarray(snap.output.obstacle_height, np.float32))
    ii, jj = np.nonzero(np.isfinite(ground))
    elevation = server.scene.added["/map/elevation"]
    assert len(ii) > 100 and len(elevation.points) == len(ii)
    xy = cm.cell_to_world(np.stack([ii, jj], 1)).astype(np.float32)
    np.testing.assert_array_equal(elevation.points[:, :2], xy)
    np.testing.assert_array_equal(elevation.points[:, 2], ground[ii, jj] + obstacle[ii, jj])
    np.testing.assert_array_equal(elevation.colors, height_colours(obstacle[ii, jj], obstacle[ii, jj] < 0.05))


def test_the_plans_sent_are_the_planners_paths(driven):
    nav, _viewer, server = driven
    gp = nav.runner.bus.latest("global_plan")
    assert gp is not None and gp.path is not None and len(gp.path) >= 2
    segs = server.scene.added["/plan/global"].points
    np.testing.assert_allclose(segs[:, 0, :2], np.asarray(gp.path, np.float32)[:-1, :2])
    np.testing.assert_allclose(segs[-1, 1, :2], np.asarray(gp.path, np.float32)[-1, :2])
    lp = nav.runner.bus.latest("local_plan")
    band = server.scene.added["/plan/teb"].points
    traj = np.asarray(lp.plan.trajectory, np.float32)
    assert len(traj) >= 2
    # the band goes out as the stream encodes it, to the millimetre
    np.testing.assert_allclose(band[:, 0, :2], traj[:-1, :2], rtol=0, atol=6e-4)
    cands = [c for c in lp.plan.candidates if len(c.band) >= 2]
    sent = server.scene.added["/plan/candidates"].points
    assert len(sent) == sum(len(c.band) - 1 for c in cands)


def test_a_later_update_moves_the_same_handles(driven):
    nav, viewer, server = driven
    robot, cloud = server.scene.added["/robot"], server.scene.added["/perception/cloud"]
    before = robot.position
    nav.runner.run_for(1.0)
    viewer._update()
    state = nav.runner.bus.latest("state")
    assert server.scene.added["/robot"] is robot
    assert robot.position == (state.pose.x, state.pose.y, state.pose.z) != before
    pts = np.asarray(nav.runner.bus.latest("map").output.points, np.float32)
    np.testing.assert_array_equal(cloud.points, pts[:: max(1, len(pts) // MAX_POINTS)])
