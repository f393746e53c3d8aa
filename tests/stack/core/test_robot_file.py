"""Robot files: the shipped ones validate and say what a replay needs; bad ones name the field."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from stack.core.robot import RobotModel
from stack.core.robot_file import ROBOTS_DIR, SIM_ROBOT_FILE, RobotFileError, load_robot_file


def test_every_shipped_robot_file_validates():
    names = sorted(p.stem for p in ROBOTS_DIR.glob("*.yaml"))
    assert {"sim", "warthog_rellis", "husky_rl_test1"} <= set(names)
    for name in names:
        rf = load_robot_file(ROBOTS_DIR / f"{name}.yaml")
        assert isinstance(rf.robot, RobotModel) and rf.topics()


def test_the_sim_file_matches_the_simulators_mounts():
    from stack.sim import SimConfig, Simulator
    from stack.worlds import load_world

    rf = load_robot_file(SIM_ROBOT_FILE)
    assert rf.robot == RobotModel()
    sim = Simulator(load_world("easy"), SimConfig(threads=1))
    ext = rf.extrinsics()
    np.testing.assert_allclose(ext["lidar"], sim.T_base_lidar, atol=1e-12)
    np.testing.assert_allclose(ext["camera_optical"], sim.T_base_camera, atol=1e-12)


def test_the_husky_has_its_rotated_imu_and_no_lidar_or_camera():
    rf = load_robot_file(ROBOTS_DIR / "husky_rl_test1.yaml")
    assert rf.lidar is None and rf.camera is None
    T = rf.imu.extrinsic.as_matrix()
    # imu_link x points along base_link -y, its z along base_link -x (roll +pi/2 then yaw -pi/2)
    np.testing.assert_allclose(T[:3, 0], [0.0, -1.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(T[:3, 3], [0.0, -0.3, 0.52])
    assert {rf.imu.topic, rf.odometry.topic, rf.gnss.topic} == {
        "/imu/data",
        "/husky_velocity_controller/odom",
        "/fix",
    }


def test_the_warthog_camera_is_the_assumed_mount_times_rellis_transform(shared_data):
    from scipy.spatial.transform import Rotation

    rf = load_robot_file(ROBOTS_DIR / "warthog_rellis.yaml")
    tf = yaml.safe_load((shared_data / "real/rellis3d/transforms.yaml").read_text())
    e = tf["os1_cloud_node-pylon_camera_node"]
    q = np.array([e["q"]["x"], e["q"]["y"], e["q"]["z"], e["q"]["w"]])
    T_os1_cam = np.eye(4)
    T_os1_cam[:3, :3] = Rotation.from_quat(q / np.linalg.norm(q)).as_matrix()
    T_os1_cam[:3, 3] = [e["t"]["x"], e["t"]["y"], e["t"]["z"]]
    expected = rf.lidar.extrinsic.as_matrix() @ T_os1_cam
    np.testing.assert_allclose(rf.camera.extrinsic.as_matrix(), expected, atol=1e-5)


@pytest.mark.parametrize(
    ("patch", "field"),
    [
        (
            {"lidar": {"topic": "/p", "frame": "l", "extrinsic": {"matrix": [[1, 0, 0, 0]] * 4}}},
            "lidar.extrinsic",
        ),
        ({"robot": {"base_height": -1}}, "robot.base_height"),
        ({"camera": {"topic": "/c"}}, "camera.frame"),
        ({"lidar": {"topic": "/p", "frame": "l", "extra": 1}}, "lidar.extra"),
    ],
)
def test_a_bad_robot_file_names_the_file_and_field(tmp_path: Path, patch, field):
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump({"name": "bad", **patch}))
    with pytest.raises(RobotFileError, match=f"bad.yaml: {field}"):
        load_robot_file(p)
    with pytest.raises(RobotFileError, match="cannot read"):
        load_robot_file(tmp_path / "missing.yaml")
