"""The Recorder's MCAP files, read back by independent decoders: mcap-ros2-support (its own ros2msg parser
and CDR reader) and rosbags' AnyReader (indexes, schemas)."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from stack.core import (
    CameraFrame,
    CameraIntrinsics,
    Costmap,
    LidarScan,
    Pose2D,
    Pose3D,
    RobotState,
    VelocityCommand,
)
from stack.localization.measurements import GnssFix, ImuMeasurement, OdometryMeasurement
from stack.recording import NAV2_OCCUPANCY, Recorder, schema_text
from stack.replay import Playback, StampedTransform
from stack.runtime.snapshots import GlobalPlanSnapshot, GoalStatus
from stack.runtime.stats import HealthSnapshot, StageHealth


def _decoded(path: Path) -> dict[str, list[tuple[str, object, int]]]:
    """topic -> [(schema name, decoded message, log time ns)] via mcap-ros2-support."""
    out: dict[str, list] = {}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            out.setdefault(channel.topic, []).append((schema.name, decoded, message.log_time))
    return out


def _stamp(msg: object) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


@pytest.fixture
def recorded(tmp_path):
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(50, 3)).astype(np.float32)
    labels = rng.integers(0, 8, size=50).astype(np.uint8)
    rgb = rng.integers(0, 256, size=(4, 6, 3)).astype(np.uint8)
    depth = rng.uniform(1, 9, size=(4, 6)).astype(np.float32)
    depth[0, 0] = np.inf
    costs = np.array([[0, 1, 126, 252], [253, 254, 255, 7]], dtype=np.uint8)
    values = {
        "/lidar/points": LidarScan(t=1.5, frame="os1", points=pts, labels=labels),
        "/camera/image": CameraFrame(
            t=1.6, frame="cam", rgb=rgb, intrinsics=CameraIntrinsics(6, 4, 5, 5, 3, 2), depth=depth
        ),
        "/imu/data": ImuMeasurement(
            t=1.7,
            orientation=np.array([0, 0, 0.6, 0.8]),
            angular_velocity=np.array([0.1, 0.2, 0.3]),
            linear_acceleration=None,
            angular_velocity_cov=np.eye(3) * 0.01,
        ),
        "/odom": OdometryMeasurement(
            t=1.8, pose=Pose3D(1, 2, 0, 0, 0, 0.5), twist=np.arange(6.0), pose_cov=np.eye(6)
        ),
        "/gps/fix": GnssFix(t=1.9, latitude=42.37, longitude=-71.14, altitude=10.0, cov=np.eye(3) * 0.81),
        "/tf": RobotState(t=2.0, pose=Pose3D(3, 4, 0, 0, 0, np.pi / 2), v=1.0, omega=0.2),
        "/tf_static": [
            StampedTransform(
                0.0, "base_link", "os1", np.array([0.2, 0, 0.8]), np.array([0, 0, 0, 1.0]), static=True
            )
        ],
        "/costmap/local": Costmap(t=2.1, frame="odom", data=costs, resolution=0.2, origin=(-1.0, -2.0)),
        "/plan/global": GlobalPlanSnapshot(t=2.2, goal_id="g1", path=np.array([[0, 0], [1, 0], [1, 1.0]])),
        "/cmd_vel": VelocityCommand(t=2.3, v=0.7, omega=-0.3),
        "/goal_pose": GoalStatus(id="g1", x=5, y=6, frame="odom", tolerance=1, state="active", t_start=2.4),
        "/diagnostics": HealthSnapshot(
            t=2.5,
            stages={"mapping": StageHealth("running"), "planning": StageHealth("failed", 2, "boom", 2.4)},
        ),
    }
    path = tmp_path / "all.mcap"
    with Recorder(path) as rec:
        for i, (topic, v) in enumerate(values.items()):
            rec.write(topic, v, 10.0 + i)
    return path, values


def test_every_message_decodes_independently_to_the_written_values(recorded):
    path, v = recorded
    d = _decoded(path)
    pc = d["/lidar/points"][0][1]
    assert pc.width == 50 and [f.name for f in pc.fields] == ["x", "y", "z", "label"]
    rec = np.frombuffer(
        bytes(pc.data),
        dtype=np.dtype(
            {
                "names": ["x", "y", "z", "label"],
                "formats": ["<f4"] * 3 + ["u1"],
                "offsets": [0, 4, 8, 12],
                "itemsize": pc.point_step,
            }
        ),
    )
    np.testing.assert_array_equal(np.stack([rec["x"], rec["y"], rec["z"]], 1), v["/lidar/points"].points)
    np.testing.assert_array_equal(rec["label"], v["/lidar/points"].labels)
    assert _stamp(pc) == pytest.approx(1.5) and pc.header.frame_id == "os1"
    img = d["/camera/image"][0][1]
    assert img.encoding == "rgb8"
    np.testing.assert_array_equal(
        np.frombuffer(bytes(img.data), np.uint8).reshape(4, 6, 3), v["/camera/image"].rgb
    )
    dep = d["/camera/image/depth"][0][1]
    np.testing.assert_array_equal(
        np.frombuffer(bytes(dep.data), "<f4").reshape(4, 6), v["/camera/image"].depth
    )
    info = d["/camera/image/camera_info"][0][1]
    assert list(info.k) == [5, 0, 3, 0, 5, 2, 0, 0, 1] and info.width == 6
    imu = d["/imu/data"][0][1]
    assert (imu.orientation.z, imu.orientation.w) == (0.6, 0.8) and imu.angular_velocity.y == 0.2
    assert imu.linear_acceleration_covariance[0] == -1.0 and imu.angular_velocity_covariance[0] == 0.01
    odom = d["/odom"][0][1]
    assert odom.pose.pose.position.y == 2 and odom.pose.pose.orientation.z == pytest.approx(np.sin(0.25))
    assert list(odom.twist.twist.angular.__slots__) and odom.twist.twist.angular.z == 5.0
    fix = d["/gps/fix"][0][1]
    assert fix.latitude == 42.37 and fix.position_covariance[0] == 0.81 and fix.position_covariance_type == 3
    tf = d["/tf"][0][1].transforms[0]
    assert (tf.header.frame_id, tf.child_frame_id, tf.transform.translation.x) == ("odom", "base_link", 3)
    assert tf.transform.rotation.z == pytest.approx(np.sqrt(0.5))
    assert d["/tf_static"][0][1].transforms[0].transform.translation.z == 0.8
    path_msg = d["/plan/global"][0][1]
    assert [(p.pose.position.x, p.pose.position.y) for p in path_msg.poses] == [(0, 0), (1, 0), (1, 1)]
    assert path_msg.poses[0].pose.orientation.w == pytest.approx(1.0)  # heading towards the next point
    assert path_msg.poses[1].pose.orientation.z == pytest.approx(np.sin(np.pi / 4))
    tw = d["/cmd_vel"][0][1]
    assert (tw.linear.x, tw.angular.z) == (0.7, -0.3)
    goal = d["/goal_pose"][0][1]
    assert (goal.pose.position.x, goal.pose.position.y, goal.header.frame_id) == (5, 6, "odom")
    diag = {s.name: s for s in d["/diagnostics"][0][1].status}
    assert diag["mapping"].level == 0 and diag["planning"].level == 2 and diag["planning"].message == "boom"
    assert {kv.key: kv.value for kv in diag["planning"].values}["errors"] == "2"
    # log times are the write times, stamps the values' own
    assert d["/cmd_vel"][0][2] == 19_000_000_000


def test_every_schema_is_present_and_rosbags_reads_the_file(recorded):
    path, _ = recorded
    with AnyReader([path]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert reader.message_count == 15  # 12 values + camera_info, depth, raw_costs
        for conn, _, raw in reader.messages():
            assert conn.msgdef.data == schema_text(conn.msgtype)
            reader.deserialize(raw, conn.msgtype)
    assert types["/costmap/local"] == "nav_msgs/msg/OccupancyGrid"
    assert types["/costmap/local/raw_costs"] == "sensor_msgs/msg/Image"
    assert types["/diagnostics"] == "diagnostic_msgs/msg/DiagnosticArray"
    assert (
        types["/goal_pose"] == "geometry_msgs/msg/PoseStamped"
        and types["/cmd_vel"] == "geometry_msgs/msg/Twist"
    )
    assert types["/plan/global"] == "nav_msgs/msg/Path" and types["/tf"] == "tf2_msgs/msg/TFMessage"


def test_occupancy_grid_uses_nav2s_mapping_and_raw_costs_are_lossless(recorded):
    path, v = recorded
    d = _decoded(path)
    grid = d["/costmap/local"][0][1]
    assert (grid.info.width, grid.info.height, grid.info.resolution) == (4, 2, pytest.approx(0.2))
    assert (grid.info.origin.position.x, grid.info.origin.position.y) == (-1.0, -2.0)
    # costmap_2d: 0 -> 0, 1..252 -> 1 + 97 (c - 1) / 251 (integer), 253 -> 99, 254 -> 100, 255 -> -1
    assert list(grid.data) == [0, 1, 49, 98, 99, 100, -1, 3]
    assert NAV2_OCCUPANCY[126] == 1 + (97 * 125) // 251
    raw = d["/costmap/local/raw_costs"][0][1]
    assert raw.encoding == "mono8" and _stamp(raw) == _stamp(grid)
    np.testing.assert_array_equal(
        np.frombuffer(bytes(raw.data), np.uint8).reshape(2, 4), v["/costmap/local"].data
    )


def test_a_crashed_recording_is_read_up_to_its_last_chunk(tmp_path):
    path = tmp_path / "crash.mcap"
    rec = Recorder(path, chunk_size=4096)
    scan = LidarScan(t=0.0, frame="os1", points=np.ones((100, 3), np.float32))
    for i in range(40):
        rec.write("/lidar/points", LidarScan(t=i * 0.1, frame="os1", points=scan.points * (i + 1)), i * 0.1)
    rec._file.close()  # the process dies: no last chunk, no summary, no footer
    with pytest.raises(Exception, match="magic"):
        AnyReader([path]).open()
    pb = Playback(path)
    msgs = list(pb)
    assert 20 <= len(msgs) < 40 and pb.report.truncated and pb.report.count("truncated") == 1
    for k, m in enumerate(msgs):  # the recovered ones are the first, intact
        np.testing.assert_array_equal(m.item.scan.points, scan.points * (k + 1))


def test_recorder_is_thread_safe_and_refuses_unknown_topics(tmp_path):
    path = tmp_path / "threads.mcap"
    rec = Recorder(path, chunk_size=2048)
    with pytest.raises(KeyError, match="/cmd_vel"):
        rec.write("/nope", VelocityCommand(0, 0, 0), 0.0)

    def writer(k: int) -> None:
        for i in range(100):
            rec.write("/cmd_vel", VelocityCommand(t=i, v=float(k), omega=float(i)), i * 0.01)
            rec.write("/goal_pose", Pose2D(k, i, 0.0), i * 0.01)

    threads = [threading.Thread(target=writer, args=(k,)) for k in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    rec.close()
    rec.close()
    with pytest.raises(RuntimeError, match="closed"):
        rec.write("/cmd_vel", VelocityCommand(0, 0, 0), 0.0)
    d = _decoded(path)
    got = sorted((m.linear.x, m.angular.z) for _, m, _ in d["/cmd_vel"])
    assert got == sorted((float(k), float(i)) for k in range(4) for i in range(100))
    assert len(d["/goal_pose"]) == 400
