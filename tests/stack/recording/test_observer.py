"""The recording observer: bus topics -> ROS 2 messages an independent reader (rosbags) opens."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from rosbags.highlevel import AnyReader

from stack.core import Costmap, LidarScan, Pose3D, RobotState, VelocityCommand
from stack.core.robot_file import SIM_ROBOT_FILE, load_robot_file
from stack.recording.navigation import NAV2_OCCUPANCY
from stack.recording.observer import RecordingObserver, episode_recording, mount_transforms
from stack.runtime.snapshots import GoalStatus, MapSnapshot


def _read(path):
    out = {}
    with AnyReader([path]) as reader:
        for conn, t_ns, raw in reader.messages():
            out.setdefault(conn.topic, []).append((conn.msgtype, t_ns, reader.deserialize(raw, conn.msgtype)))
    return out


def test_bus_topics_are_written_with_their_ros_types_and_the_mounts(tmp_path):
    path = tmp_path / "r.mcap"
    obs = RecordingObserver(path, static=mount_transforms(load_robot_file(SIM_ROBOT_FILE).extrinsics()))
    state = RobotState(0.5, Pose3D(1.0, 2.0, 0.46, 0.0, 0.0, 0.3), 1.2, 0.1)
    costs = np.array([[0, 100, 253], [254, 255, 1]], np.uint8)
    cm = Costmap(0.5, "odom", costs, 0.2, (-1.0, -2.0))
    snap = MapSnapshot(0.5, SimpleNamespace(local_inflated=cm, global_=cm), {}, 0)
    obs.on_publish("truth_state", state, 0.5)
    obs.on_publish(
        "scan", LidarScan(0.5, "lidar", np.ones((4, 3), np.float32), np.arange(4, dtype=np.uint8)), 0.5
    )
    obs.on_publish("map", snap, 0.55)
    obs.on_publish("cmd", VelocityCommand(0.6, 0.8, -0.2), 0.6)
    obs.on_publish("goal", GoalStatus("g", 5.0, 1.0, "odom", 1.0, "active", 0.0), 0.6)
    obs.on_publish("cloud", object(), 0.6)  # not recorded: no crash, nothing written
    obs.on_publish("cmd", "not a command", 0.7)  # fails to encode: logged and counted, never raised
    obs.close()
    assert obs.failures == {"/cmd_vel": 1}
    got = _read(path)
    types = {k: v[0][0] for k, v in got.items()}
    assert types == {
        "/tf_static": "tf2_msgs/msg/TFMessage",
        "/ground_truth/odom": "nav_msgs/msg/Odometry",
        "/tf": "tf2_msgs/msg/TFMessage",
        "/lidar/points": "sensor_msgs/msg/PointCloud2",
        "/costmap/local": "nav_msgs/msg/OccupancyGrid",
        "/costmap/local/raw_costs": "sensor_msgs/msg/Image",
        "/costmap/global": "nav_msgs/msg/OccupancyGrid",
        "/costmap/global/raw_costs": "sensor_msgs/msg/Image",
        "/cmd_vel": "geometry_msgs/msg/Twist",
        "/goal_pose": "geometry_msgs/msg/PoseStamped",
    }
    frames = {t.child_frame_id for t in got["/tf_static"][0][2].transforms}
    assert frames == {"lidar", "camera_optical"}
    grid = got["/costmap/local"][0][2]
    np.testing.assert_array_equal(np.asarray(grid.data), NAV2_OCCUPANCY[costs].reshape(-1))
    assert list(np.asarray(grid.data)) == [0, 39, 99, 100, -1, 1]  # Nav2: 1 + 97 * (c - 1) // 251
    raw = got["/costmap/local/raw_costs"][0][2]
    np.testing.assert_array_equal(np.asarray(raw.data).reshape(2, 3), costs)
    odom = got["/ground_truth/odom"][0][2]
    assert odom.pose.pose.position.x == 1.0 and odom.twist.twist.linear.x == 1.2
    assert got["/cmd_vel"][0][2].linear.x == 0.8 and got["/cmd_vel"][0][1] == 600_000_000


def test_an_episode_recording_is_named_after_the_episode_and_observes_the_runner(tmp_path):
    from stack.bench.protocol import EpisodeSpec

    added = []
    runner = SimpleNamespace(add_observer=added.append)
    spec = EpisodeSpec("lidar-real-params", "easy", "10m", 1, 7)
    obs = episode_recording(tmp_path / "rec", spec, runner)
    obs.on_publish("cmd", VelocityCommand(0.1, 0.5, 0.0), 0.1)
    obs.close()
    assert added == [obs]
    assert obs.path == tmp_path / "rec" / "lidar-real-params_easy_10m_run1.mcap"
    assert set(_read(obs.path)) == {"/tf_static", "/cmd_vel"}
