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
