"""The live ROS 2 source with a fake DDS node: subscriptions and QoS from the robot file, inputs turned into
the replay source's topics stamped at their receive time, bad input dropped and counted while the stage
keeps running, staleness, receive rates and type mismatches in info()."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from stack.bench.protocol import stack_config
from stack.core import CameraFrame, CameraIntrinsics, LidarScan, Pose3D, RobotState
from stack.core.robot_file import SIM_ROBOT_FILE, MeasurementSensor, load_robot_file
from stack.localization.measurements import ImuMeasurement
from stack.recording.sensors import encode_frame, encode_imu, encode_odometry, encode_scan, transform_msg
from stack.replay.types import StampedTransform
from stack.runtime.stage import Inputs
from stack.runtime.stages.ros2_source import Ros2Source
from tests.stack.runtime.ros2_fakes import M, fake_binding

ROBOT = load_robot_file(SIM_ROBOT_FILE).model_copy(
    update={"imu": MeasurementSensor(topic="/imu/data", frame="imu")}
)


def _source(robot=ROBOT, *, use_sim_time=False):
    binding, node = fake_binding()
    src = Ros2Source(
        stack_config("lidar-real-params", "easy"), robot, binding=binding, use_sim_time=use_sim_time
    )
    src.setup()
    return src, node


def _step(src, t=10.0):
    return src.step(Inputs({}, t, frozenset()), t) or {}


def _odom(t=5.0, x=1.0):
    state = RobotState(t, Pose3D(x, 2.0, 0.0, 0.0, 0.0, 0.3), 0.5, 0.1, "odom")
    return encode_odometry(state)[0][2]


def _scan(t=5.0, n=50):
    pts = np.random.default_rng(0).uniform(1, 5, (n, 3)).astype(np.float32)
    return encode_scan(LidarScan(t, "lidar", pts))[0][2]


def _frame(t=5.0, w=64, h=48):
    intr = CameraIntrinsics(w, h, 50.0, 50.0, w / 2, h / 2)
    frame = CameraFrame(t, "camera_optical", np.full((h, w, 3), 90, np.uint8), intr)
    (_, _, img), (_, _, info) = encode_frame(frame)[:2]
    return img, info


def test_subscribes_the_robot_files_topics_with_ros2_qos():
    src, node = _source()
    assert node.subs["/lidar/points"][:2] == (M["sensor_msgs/msg/PointCloud2"], "SENSOR")
    assert node.subs["/ground_truth/odom"][:2] == (M["nav_msgs/msg/Odometry"], "SENSOR")
    assert node.subs["/camera/image"][:2] == (M["sensor_msgs/msg/Image"], "SENSOR")
    assert node.subs["/camera/image/camera_info"][:2] == (M["sensor_msgs/msg/CameraInfo"], "SENSOR")
    assert node.subs["/imu/data"][:2] == (M["sensor_msgs/msg/Imu"], "SENSOR")
    assert node.subs["/tf"][:2] == (M["tf2_msgs/msg/TFMessage"], "RELIABLE")
    assert node.subs["/tf_static"][:2] == (M["tf2_msgs/msg/TFMessage"], "LATCHED")
    assert "/clock" not in node.subs
    sim, sim_node = _source(use_sim_time=True)
    assert sim_node.subs["/clock"][:2] == (M["rosgraph_msgs/msg/Clock"], "SENSOR")
    compressed = ROBOT.model_copy(
        update={"camera": ROBOT.camera.model_copy(update={"topic": "/camera/image/compressed"})}
    )
    _, c_node = _source(compressed)
    assert c_node.subs["/camera/image/compressed"][0] is M["sensor_msgs/msg/CompressedImage"]


def test_state_and_scan_stamped_at_receipt_with_the_mount_pose():
    src, node = _source()
    node.deliver("/ground_truth/odom", _odom(), age_s=0.2)
    node.deliver("/lidar/points", _scan(), age_s=0.05)
    out = _step(src, t=10.0)
    state, scan = out["truth_state"], out["scan"]
    assert state.t == pytest.approx(9.8, abs=0.02) and state.v == pytest.approx(0.5)
    assert state.pose.x == pytest.approx(1.0) and state.pose.yaw == pytest.approx(0.3)
    assert scan.t == pytest.approx(9.95, abs=0.02) and len(scan.points) == 50
    expected = state.pose.matrix() @ ROBOT.lidar.extrinsic.as_matrix()  # no tf: state x robot-file mount
    np.testing.assert_allclose(scan.sensor_pose.matrix(), expected, atol=1e-9)
    assert _step(src, t=10.02) == {}  # nothing new arrived: nothing published (the gate sees age grow)


def test_tf_edge_wins_over_the_robot_file_mount():
    src, node = _source()
    mount = StampedTransform(
        0.0, "base_link", "lidar", np.array([0.0, 0.0, 1.25]), np.array([0, 0, 0, 1.0]), True
    )
    node.deliver("/tf_static", M["tf2_msgs/msg/TFMessage"](transforms=[transform_msg(mount)]))
    node.deliver("/ground_truth/odom", _odom())
    node.deliver("/lidar/points", _scan())
    scan = _step(src)["scan"]
    assert scan.sensor_pose.z == pytest.approx(1.25)


def test_bad_inputs_are_dropped_counted_and_the_stage_keeps_running():
    src, node = _source()
    node.deliver("/ground_truth/odom", _odom())
    bad_step = dataclasses.replace(_scan(), point_step=64)  # the data holds 12-byte points
    node.deliver("/lidar/points", bad_step)
    img, info = _frame(w=64, h=48)
    node.deliver("/camera/image/camera_info", dataclasses.replace(info, width=128, height=96))
    node.deliver("/camera/image", img)
    nan_imu = ImuMeasurement(5.0, None, np.array([np.nan, 0.0, 0.0]), np.zeros(3), frame="imu")
    node.deliver("/imu/data", encode_imu(nan_imu)[0][2])
    out = _step(src)
    assert set(out) == {"truth_state"}
    info_ = src.info()
    assert info_["topics"]["/lidar/points"]["dropped"] == {"bad_message": 1}
    assert info_["topics"]["/camera/image"]["dropped"] == {"bad_message": 1}
    assert info_["topics"]["/imu/data"]["dropped"] == {"bad_message": 1}
    assert info_["dropped"] == 3
    # good messages afterwards go through
    node.deliver("/lidar/points", _scan(t=5.1))
    node.deliver("/camera/image/camera_info", info)
    node.deliver("/camera/image", img)
    node.deliver(
        "/imu/data", encode_imu(ImuMeasurement(5.1, None, np.zeros(3), np.zeros(3), frame="imu"))[0][2]
    )
    out = _step(src, t=10.1)
    assert {"scan", "frame", "imu"} <= set(out)
    assert out["frame"].intrinsics.fx == pytest.approx(50.0)
    assert src.info()["dropped"] == 3


def test_image_size_disagreeing_with_camera_info_names_both_sizes():
    src, node = _source()
    node.deliver("/ground_truth/odom", _odom())
    img, info = _frame(w=64, h=48)
    node.deliver("/camera/image/camera_info", dataclasses.replace(info, width=128, height=96))
    node.deliver("/camera/image", img)
    _step(src)
    assert src.last_drop == "/camera/image: bad_message: image 64x48 but CameraInfo 128x96"


def test_a_scan_without_any_pose_is_dropped_as_missing_transform():
    src, node = _source()
    node.deliver("/lidar/points", _scan())
    assert "scan" not in _step(src)
    assert src.info()["topics"]["/lidar/points"]["dropped"] == {"missing_transform": 1}


def test_staleness_and_rates_from_receive_times():
    src, node = _source()
    for k in range(11):  # 10 Hz over the last second
        node.deliver("/lidar/points", _scan(t=5.0 + 0.1 * k), age_s=1.0 - 0.1 * k)
    node.deliver("/ground_truth/odom", _odom(), age_s=0.8)  # older than timeouts.state_s = 0.5
    _step(src)
    topics = src.info()["topics"]
    assert topics["/lidar/points"]["rate_hz"] == pytest.approx(10.0, rel=0.1)
    assert topics["/lidar/points"]["received"] == 11
    assert topics["/lidar/points"]["stale"] is False
    assert topics["/ground_truth/odom"]["stale"] is True
    assert topics["/imu/data"]["stale"] is True and topics["/imu/data"]["age_s"] is None  # never received
    assert topics["/tf"]["stale"] is None  # no timeout for tf
    assert set(src.info()["stale"]) >= {"/ground_truth/odom", "/imu/data", "/camera/image"}


def test_type_mismatches_from_discovery_are_reported():
    src, node = _source()
    node.mismatches = [
        ("/lidar/points", "sensor_msgs::msg::dds_::PointCloud2_", "sensor_msgs::msg::dds_::LaserScan_")
    ]
    assert src.info()["type_mismatches"] == [
        {
            "topic": "/lidar/points",
            "ours": "sensor_msgs::msg::dds_::PointCloud2_",
            "theirs": "sensor_msgs::msg::dds_::LaserScan_",
        }
    ]


def test_state_from_tf_when_the_robot_file_has_no_state_topic():
    robot = ROBOT.model_copy(update={"state_topic": None})
    src, node = _source(robot)
    assert "/ground_truth/odom" not in node.subs
    TF = M["tf2_msgs/msg/TFMessage"]
    for k, x in enumerate((0.0, 0.1)):
        state = RobotState(5.0 + 0.1 * k, Pose3D(x, 0.0, 0.0, 0.0, 0.0, 0.0))
        tf = StampedTransform(state.t, "odom", "base_link", np.array([x, 0.0, 0.0]), np.array([0, 0, 0, 1.0]))
        node.deliver("/tf", TF(transforms=[transform_msg(tf)]))
        out = _step(src, t=10.0 + 0.1 * k)
    assert out["truth_state"].pose.x == pytest.approx(0.1)
    assert out["truth_state"].v == pytest.approx(1.0)


def test_sim_time_clock_gives_header_delays():
    src, node = _source(use_sim_time=True)
    node.deliver(
        "/clock", M["rosgraph_msgs/msg/Clock"](clock=M["builtin_interfaces/msg/Time"](sec=105, nanosec=0))
    )
    node.deliver("/ground_truth/odom", _odom(t=104.75))
    _step(src)
    assert src.info()["topics"]["/ground_truth/odom"]["delay_s"] == pytest.approx(0.25, abs=0.01)
    assert src.info()["robot_time"] == pytest.approx(105.0)


def test_ros2_config_takes_the_robot_files_body_and_timeouts(tmp_path):
    import yaml

    from stack.runtime.stages.ros2_source import ros2_config

    data = ROBOT.model_dump(mode="json")
    data["robot"]["max_vel_forward"] = 0.7
    data["timeouts"].update(state_s=0.2, lidar_s=0.3, camera_s=0.4)
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(data))
    config = ros2_config(stack_config("lidar-real-params", "easy"), str(path))
    assert config.source.kind == "ros2" and config.source.robot == str(path)
    assert config.robot.max_vel_forward == 0.7 and config.planning.teb.max_vel_x <= 0.7
    assert config.safety.state_timeout_s == 0.2
    assert config.safety.perception_timeout_s == 0.4  # the slower of the LiDAR and the camera
    assert config.planning.mppi.vx_max <= 0.7  # every planner's limits follow the robot's
    with pytest.raises(ValueError, match="needs source.robot"):
        from stack.core.source_config import SourceConfig

        SourceConfig(kind="ros2")


def test_a_depth_image_of_the_same_stamp_is_attached_to_the_frame():
    src, node = _source()
    node.deliver("/ground_truth/odom", _odom())
    img, info = _frame(t=5.0, w=64, h=48)
    depth = np.full((48, 64), 7.5, np.float32)
    depth[0, 0] = np.inf  # sky: no depth on the wire
    intr = CameraIntrinsics(64, 48, 50.0, 50.0, 32, 24)
    frame = CameraFrame(5.0, "camera_optical", np.zeros((48, 64, 3), np.uint8), intr, depth=depth)
    depth_msg = dict((s, m) for s, _, m in encode_frame(frame))["/depth"]
    node.deliver("/camera/image/depth", depth_msg)
    node.deliver("/camera/image/camera_info", info)
    node.deliver("/camera/image", img)
    out = _step(src)["frame"]
    assert out.depth is not None and out.depth[1, 1] == pytest.approx(7.5) and np.isinf(out.depth[0, 0])
    np.testing.assert_array_equal(out.rgb, np.full((48, 64, 3), 90, np.uint8))


def test_slam_map_points_are_projected_into_the_frame_and_stale_ones_dropped():
    """Map points in the optical frame project with the frame's CameraInfo; points older than the robot
    file's map_points_max_age_s at the image's stamp are not used (a drop of the map points topic)."""
    cam = ROBOT.camera.model_copy(update={"map_points_topic": "/slam/points"})
    src, node = _source(ROBOT.model_copy(update={"camera": cam}))
    node.deliver("/ground_truth/odom", _odom())
    pts = np.array([[0.0, 0.0, 4.0], [1.0, -0.5, 2.0], [0.0, 0.0, -1.0], [50.0, 0.0, 1.0]], np.float32)
    cloud = encode_scan(LidarScan(4.8, "camera_optical", pts))[0][2]
    node.deliver("/slam/points", cloud)
    img, info = _frame(t=5.0, w=64, h=48)
    node.deliver("/camera/image/camera_info", info)
    node.deliver("/camera/image", img)
    sparse = _step(src)["frame"].sparse
    # behind the camera and outside the image: left out; the rest at u = fx x / z + cx, depth z
    np.testing.assert_allclose(sparse.depth, [4.0, 2.0])
    np.testing.assert_allclose(sparse.uv, [[32.0, 24.0], [32.0 + 50.0 * 0.5, 24.0 - 50.0 * 0.25]])
    late, _ = _frame(t=6.0, w=64, h=48)
    node.deliver("/camera/image", late)
    assert _step(src, t=11.0)["frame"].sparse is None
    assert src.dropped["/slam/points"]["stale"] == 1
