"""RobotSim with a fake node: it publishes the robot file's topics with the robot's stamps, applies a fresh
cmd_vel and stops on a stale one (its base controller's timeout)."""

from __future__ import annotations

import time

import pytest

from stack.core.robot_file import SIM_ROBOT_FILE, MeasurementSensor, load_robot_file
from stack.ros2.robot_sim import RobotSim
from tests.stack.runtime.ros2_fakes import M, fake_binding

ROBOT = load_robot_file(SIM_ROBOT_FILE).model_copy(
    update={
        "imu": MeasurementSensor(topic="/imu/data", frame="imu_link"),
        "odometry": MeasurementSensor(topic="/wheel/odom", frame="odom"),
        "gnss": MeasurementSensor(topic="/gps/fix", frame="gps"),
    }
)


@pytest.fixture(scope="module")
def robot():
    from stack.sim import SimConfig
    from stack.sim.config import LidarConfig

    binding, node = fake_binding()
    sim = RobotSim(
        "easy",
        ROBOT,
        binding=binding,
        sim_config=SimConfig(threads=1, lidar=LidarConfig(channels=8, columns=64)),
    )
    return sim, node


def test_publishes_the_robot_files_topics(robot):
    sim, node = robot
    for _ in range(10):
        sim.step(0.02)
    assert node.subs["/cmd_vel"][:2] == (M["geometry_msgs/msg/Twist"], "COMMAND")
    for topic, msg_type, qos in (
        ("/ground_truth/odom", "nav_msgs/msg/Odometry", "SENSOR"),
        ("/lidar/points", "sensor_msgs/msg/PointCloud2", "SENSOR"),
        ("/imu/data", "sensor_msgs/msg/Imu", "SENSOR"),
        ("/wheel/odom", "nav_msgs/msg/Odometry", "SENSOR"),
        ("/gps/fix", "sensor_msgs/msg/NavSatFix", "SENSOR"),
        ("/tf", "tf2_msgs/msg/TFMessage", "RELIABLE"),
        ("/tf_static", "tf2_msgs/msg/TFMessage", "LATCHED"),
    ):
        assert node.pubs[topic][:2] == (M[msg_type], qos), topic
        assert node.sent(topic), topic
    assert len(node.sent("/ground_truth/odom")) == 11  # one at start, one per step
    assert len(node.sent("/lidar/points")) == 2  # 10 Hz over 0.2 s
    imu = node.sent("/imu/data")[-1]
    assert imu.header.frame_id == "imu_link"
    stamp = node.sent("/ground_truth/odom")[-1].header.stamp
    assert abs(stamp.sec + stamp.nanosec * 1e-9 - time.time()) < 60  # the wall clock, not simulated seconds
    (static,) = node.sent("/tf_static")
    assert {t.child_frame_id for t in static.transforms} == {"lidar", "camera_optical"}
    assert node.sent("/wheel/odom")[-1].child_frame_id == "base_link"


def test_applies_a_fresh_cmd_vel_and_stops_on_a_stale_one(robot):
    sim, node = robot
    Twist, V3 = M["geometry_msgs/msg/Twist"], M["geometry_msgs/msg/Vector3"]
    node.deliver("/cmd_vel", Twist(linear=V3(x=0.5, y=0.0, z=0.0), angular=V3(x=0.0, y=0.0, z=0.1)))
    assert sim.command() == (0.5, 0.1)
    x0 = sim.sim.state.pose.x
    for _ in range(20):
        sim.step(0.02)
    assert sim.sim.state.pose.x > x0 + 0.05
    node.deliver(
        "/cmd_vel", Twist(linear=V3(x=0.5, y=0.0, z=0.0), angular=V3(x=0.0, y=0.0, z=0.0)), age_s=1.0
    )
    assert sim.command() == (0.0, 0.0)  # older than base_timeout_s: the base stops
