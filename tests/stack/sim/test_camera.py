"""Camera: metric z-depth against analytic geometry, labels, frames and texture for corner detectors."""

from __future__ import annotations

import cv2
import numpy as np

from stack.core import Pose2D, SemanticClass
from stack.sim import Simulator

WALL = {"kind": "wall", "id": "wall", "x": 8.5, "y": 0.0, "z": 2.5, "size": [1.0, 40.0, 5.0]}  # face at x = 8


def test_depth_to_wall_matches_analytic_distance(world_factory) -> None:
    sim = Simulator(world_factory([WALL]))
    sim.reset(Pose2D(0.0, 0.0, 0.3))  # yawed: z-depth varies across the wall
    frame = sim.camera_frame()
    assert frame.rgb.shape == (360, 640, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth.dtype == np.float32 and frame.labels.dtype == np.uint8
    T = frame.sensor_pose.matrix()
    np.testing.assert_allclose(T, sim.state.pose.matrix() @ sim.T_base_camera, atol=1e-9)
    v, u = np.nonzero(frame.labels == SemanticClass.WALL)
    assert len(u) > 10_000
    K = frame.intrinsics
    rays = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones(len(u))], axis=1)  # optical, z = 1
    world_dirs = rays @ T[:3, :3].T
    expected = (8.0 - T[0, 3]) / world_dirs[:, 0]  # z-depth: the ray's z component is 1
    np.testing.assert_allclose(frame.depth[v, u], expected, rtol=0.01)


def test_optical_frame_axes_and_sky(world_factory) -> None:
    sim = Simulator(world_factory())
    frame = sim.camera_frame()
    R = frame.sensor_pose.rotation()
    np.testing.assert_allclose(R[:, 2], [1.0, 0.0, 0.0], atol=1e-9)  # z forward
    np.testing.assert_allclose(R[:, 0], [0.0, -1.0, 0.0], atol=1e-9)  # x right
    np.testing.assert_allclose(R[:, 1], [0.0, 0.0, -1.0], atol=1e-9)  # y down
    sky = frame.labels == SemanticClass.NONE
    assert sky[:100].all() and not sky[-100:].any()
    assert np.all(np.isinf(frame.depth[sky])) and np.all(np.isfinite(frame.depth[~sky]))
    # flat ground at z = 0 seen from 0.76 m: depth at the bottom row follows the pinhole model
    v = 359
    K = frame.intrinsics
    expected = 0.76 * K.fy / (v - K.cy)
    np.testing.assert_allclose(frame.depth[v, 100:540], expected, rtol=0.01)


def test_texture_gives_corner_features_and_shading(world_factory) -> None:
    rock = {
        "kind": "rock",
        "id": "r",
        "footprint": [[5, -1], [7, -1.5], [7.5, 1], [5.5, 1.5]],
        "height_above_ground": 1.5,
    }
    sim = Simulator(world_factory([rock]))
    frame = sim.camera_frame()
    gray = cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2GRAY)
    corners = cv2.goodFeaturesToTrack(gray, maxCorners=150, qualityLevel=0.01, minDistance=30)
    assert corners is not None and len(corners) >= 60
    rock_px = frame.rgb[frame.labels == SemanticClass.ROCK].astype(float)
    assert len(rock_px) > 1000 and rock_px.std() > 10  # textured and shaded, not flat colour
    sky = frame.rgb[frame.labels == SemanticClass.NONE]
    assert np.all(sky == sim.config.camera.sky_rgb)


def test_grass_is_seen_by_the_camera(world_factory) -> None:
    grass = {"id": "g", "x": 5.0, "y": 0.0, "size": [3.0, 3.0], "height": 1.5}
    frame = Simulator(world_factory(grass=[grass])).camera_frame()
    g = frame.labels == SemanticClass.GRASS
    assert g.sum() > 5000
    d = frame.depth[g]
    assert d.min() > 3.0 - 0.9 and d.max() < 6.5 + 0.9  # from the entry face (x = 3.5) into the volume


def test_coarse_to_fine_matches_a_full_per_pixel_cast() -> None:
    from stack.worlds import load_world

    sim = Simulator(load_world("medium"))
    sim.reset(Pose2D(15.0, -5.0, -0.3))
    frame = sim.camera_frame()
    T = frame.sensor_pose.matrix()
    cam = sim._camera
    dirs = np.ascontiguousarray((cam.directions.astype(float) @ T[:3, :3].T).astype(np.float32))
    full = sim.scene.cast(T[:3, 3], dirs, sim.config.camera.max_range)
    labels = full.label.reshape(frame.labels.shape)
    depth = (full.distance * cam.dz).reshape(frame.depth.shape)
    assert np.mean(labels == frame.labels) > 0.999
    same = (labels == frame.labels) & np.isfinite(depth)
    np.testing.assert_allclose(frame.depth[same], depth[same], rtol=1e-3)
