from __future__ import annotations

import numpy as np

from stack.core import LidarScan, Pose3D
from stack.perception import LidarPerception, LidarPerceptionConfig


def _scan(points, labels=None):
    return LidarScan(t=1.0, frame="lidar", points=np.asarray(points, np.float32), labels=labels)


def test_transform_selffilter_crop_nan_and_labels():
    robot = Pose3D(10.0, 5.0, 0.46, 0.0, 0.0, np.pi / 2)
    T_base_lidar = Pose3D(0.0, 0.0, 0.5).matrix()
    T_odom_sensor = robot.matrix() @ T_base_lidar
    pts = [
        [3.0, 0.0, 0.0],  # kept: 3 m ahead, base z = 0.5
        [0.5, 0.2, -0.3],  # self return: inside the robot box
        [np.nan, 0.0, 0.0],  # invalid
        [np.inf, 1.0, 1.0],  # invalid
        [0.1, 0.0, 0.0],  # below min range
        [5.0, 0.0, 10.0],  # above max height in base_link
        [250.0, 0.0, 0.0],  # beyond max range
    ]
    labels = np.arange(7, dtype=np.uint8)
    out = LidarPerception(LidarPerceptionConfig()).process(
        _scan(pts, labels), T_odom_sensor, robot_pose=robot
    )
    assert out.frame == "odom" and out.points.dtype == np.float32
    assert out.points.shape == (1, 3)
    # 3 m along base x = +y in odom (yaw 90 deg), z = 0.46 + 0.5
    np.testing.assert_allclose(out.points[0], [10.0, 8.0, 0.96], atol=1e-5)
    assert out.labels.tolist() == [0]
    assert out.info["dropped_invalid"] == 2 and out.info["dropped_self"] == 1
    assert out.info["dropped_height"] == 1 and out.info["dropped_range"] == 2


def test_empty_and_all_invalid_scans_give_empty_clouds():
    lp = LidarPerception()
    empty = lp.process(_scan(np.zeros((0, 3))), np.eye(4), robot_pose=Pose3D())
    assert empty.points.shape == (0, 3) and "empty" in empty.info
    nan = lp.process(_scan(np.full((5, 3), np.nan)), np.eye(4), robot_pose=Pose3D())
    assert nan.points.shape == (0, 3) and "empty" in nan.info


def test_voxel_downsampling_keeps_one_point_per_voxel():
    rng = np.random.default_rng(0)
    pts = np.concatenate(
        [rng.uniform(0, 0.09, (50, 3)) + [5, 0, 0], rng.uniform(0, 0.09, (50, 3)) + [6, 0, 0]]
    )
    cfg = LidarPerceptionConfig(voxel_size=0.1, self_box_margin=0.0)
    out = LidarPerception(cfg).process(_scan(pts), np.eye(4), robot_pose=Pose3D())
    assert len(out.points) in (2, 3, 4)  # two clusters; a cluster may straddle a voxel border
    assert len(out.points) < 10


def _numpy_process(pts, T_odom_sensor, robot_pose, cfg, robot):
    """The numpy passes the compiled screening and box filter replace: (points, kept indices, info)."""
    from stack.core import invert_transform, transform_points

    finite = np.all(np.isfinite(pts), axis=1)
    rng = np.linalg.norm(pts, axis=1)
    keep = finite & (rng >= cfg.min_range) & (rng <= cfg.max_range)
    info = {"dropped_invalid": int((~finite).sum()), "dropped_range": int((finite & ~keep).sum())}
    T_base_sensor = invert_transform(robot_pose.matrix()) @ T_odom_sensor
    base = transform_points(T_base_sensor, np.where(finite[:, None], pts, 0.0).astype(np.float64))
    m = cfg.self_box_margin
    inside = (
        (np.abs(base[:, 0]) <= robot.half_length + m)
        & (np.abs(base[:, 1]) <= robot.half_width + m)
        & (base[:, 2] >= -robot.base_height - m)
        & (base[:, 2] <= cfg.self_box_z_max + m)
    )
    info["dropped_self"] = int((keep & inside).sum())
    keep &= ~inside
    height_ok = (base[:, 2] >= cfg.min_height) & (base[:, 2] <= cfg.max_height)
    info["dropped_height"] = int((keep & ~height_ok).sum())
    keep &= height_ok
    idx = np.flatnonzero(keep)
    return transform_points(robot_pose.matrix(), base[idx]).astype(np.float32), idx, info


def test_compiled_screening_equals_the_numpy_passes_bit_for_bit():
    from stack.core import RobotModel

    rng = np.random.default_rng(5)
    pts = (rng.standard_normal((20000, 3)) * np.array([6.0, 6.0, 1.5])).astype(np.float32)
    pts[:500] *= np.float32(0.12)  # near the range bound and in the self box
    pts[rng.random(len(pts)) < 0.03, rng.integers(0, 3)] = np.nan
    pts[rng.random(len(pts)) < 0.01, 1] = np.inf
    robot = Pose3D(3.0, -2.0, 0.4, 0.05, -0.03, 1.1)
    T_odom_sensor = robot.matrix() @ Pose3D(0.2, 0.0, 0.5, 0.0, 0.1, 0.0).matrix()
    cfg = LidarPerceptionConfig(min_range=0.7, max_range=14.3, min_height=-1.1, max_height=1.3)
    labels = np.arange(len(pts), dtype=np.int32)
    out = LidarPerception(cfg).process(_scan(pts, labels), T_odom_sensor, robot_pose=robot)
    ref_pts, ref_idx, ref_info = _numpy_process(pts, T_odom_sensor, robot, cfg, RobotModel())
    assert min(ref_info.values()) > 20  # every filter dropped something
    assert {k: out.info[k] for k in ref_info} == ref_info
    assert np.array_equal(out.labels, ref_idx)
    assert out.points.tobytes() == ref_pts.tobytes()
