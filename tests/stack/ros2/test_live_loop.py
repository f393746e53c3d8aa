"""Two participants in one process over loopback DDS: the simulator plays a ROS 2 robot (RobotSim), the
live source turns its odometry, tf and clouds into ``truth_state`` and ``scan``, the pipeline maps them,
and the outputs' OccupancyGrid (latched: a late subscriber still gets it) and cmd_vel arrive at a test
subscriber; the robot moves under a non-zero cmd_vel and stops when the commands stop."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
import yaml

from stack.bench.protocol import stack_config
from stack.core import VelocityCommand
from stack.core.robot_file import SIM_ROBOT_FILE, MeasurementSensor, load_robot_file
from stack.recording.navigation import NAV2_OCCUPANCY
from stack.ros2 import COMMAND, LATCHED, Ros2Node, msgs
from stack.ros2.outputs import Ros2Outputs
from stack.ros2.robot_sim import RobotSim
from stack.runtime import SteppedRunner
from stack.runtime.observer import RunnerObserver
from stack.runtime.stages.localization import LocalizationStage
from stack.runtime.stages.mapping import MappingStage
from stack.runtime.stages.perception import PerceptionStage
from stack.runtime.stages.ros2_source import Ros2Source, ros2_config


def _wait(cond, timeout=10.0, what="condition"):
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.01)


class _Latest:
    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.msgs: list = []

    def __call__(self, msg, mono) -> None:
        with self.lock:
            self.msgs.append(msg)


class _Published(RunnerObserver):
    """The first and the newest value of every bus topic."""

    def __init__(self) -> None:
        self.first: dict = {}
        self.last: dict = {}

    def on_publish(self, topic, value, t) -> None:
        self.first.setdefault(topic, value)
        self.last[topic] = value


@pytest.fixture
def robot_path(tmp_path, dds_config):
    robot = load_robot_file(SIM_ROBOT_FILE).model_copy(update={"dds": dds_config})
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(robot.model_dump(mode="json")))
    return path


def test_sim_robot_over_dds_to_costmap_and_cmd_vel(robot_path, dds_config):
    from stack.sim import SimConfig
    from stack.sim.config import LidarConfig

    config = ros2_config(stack_config("lidar-real-params", "easy"), str(robot_path))
    robot = load_robot_file(robot_path)
    sim = RobotSim(
        "easy", robot, sim_config=SimConfig(threads=1, lidar=LidarConfig(channels=16, columns=256))
    )
    source = Ros2Source(config, robot)
    outputs = Ros2Outputs(robot)
    watcher = Ros2Node(dds_config, name="watcher")
    twists = _Latest()
    watcher.subscribe("/cmd_vel", msgs.Twist, COMMAND, twists)
    try:
        source.setup()
        subs = source.subscriptions
        _wait(lambda: sim.matched("/lidar/points") > 0, what="the source to match the robot's cloud")
        for _ in range(10):  # 0.2 s of driving: odometry every step, a cloud every 0.1 s
            sim.step(0.02)
        _wait(
            lambda: (
                subs["/lidar/points"].inbox.received >= 1 and subs["/ground_truth/odom"].inbox.received >= 1
            )
        )
        _wait(lambda: subs["/tf_static"].inbox.received >= 1, what="the latched mounts")

        stages = [source, LocalizationStage(config), PerceptionStage(config), MappingStage(config)]
        runner = SteppedRunner(stages, config)
        runner.add_observer(outputs)
        seen = _Published()
        runner.add_observer(seen)
        runner.run_for(1.0)
        state, scan = seen.first["truth_state"], seen.first["scan"]
        truth = sim.sim.state.pose
        assert (state.pose.x, state.pose.y, state.pose.yaw) == pytest.approx(
            (truth.x, truth.y, truth.yaw), abs=1e-6
        )
        assert len(scan.points) > 500
        # the sensor pose comes from the robot's tf_static mount (the simulator's 0.55 m)
        assert scan.sensor_pose.z - state.pose.z == pytest.approx(0.55, abs=1e-6)
        assert "map" in seen.last

        outputs.publish_others()
        cm = seen.last["map"].local_inflated  # the newest map is the one published
        late = _Latest()  # subscribes after the grid was published: transient local delivers it
        watcher.subscribe("/local_costmap/costmap", msgs.OccupancyGrid, LATCHED, late)
        _wait(lambda: late.msgs, what="the latched local costmap")
        grid = late.msgs[-1]
        assert (grid.info.width, grid.info.height) == (cm.data.shape[1], cm.data.shape[0])
        np.testing.assert_array_equal(grid.data, NAV2_OCCUPANCY[cm.data].reshape(-1))

        # closed loop: a forward command reaches the robot and moves it; no command: zero, it stops
        x0 = sim.sim.state.pose.x
        for _ in range(25):
            outputs.on_publish("cmd", VelocityCommand(0.0, 0.4, 0.0, "tracking"), 0.0)
            outputs.tick()
            time.sleep(0.01)
            sim.step(0.02)
        _wait(lambda: any(m.linear.x > 0.1 for m in twists.msgs), what="a non-zero cmd_vel")
        assert sim.sim.state.pose.x > x0 + 0.02
        time.sleep(robot.ros2.cmd_timeout_s + 0.05)
        outputs.tick()
        _wait(lambda: twists.msgs[-1].linear.x == 0.0, what="a zero cmd_vel once the gate fell silent")
        _wait(lambda: sim.command() == (0.0, 0.0), what="the robot to apply the zero")
    finally:
        watcher.close()
        outputs.close()
        source.close()
        sim.close()


def test_bad_input_over_the_wire_is_dropped_and_a_foreign_type_is_reported(robot_path, dds_config):
    from stack.core import LidarScan
    from stack.localization.measurements import ImuMeasurement
    from stack.recording.sensors import encode_imu, encode_scan
    from stack.ros2 import SENSOR
    from stack.ros2.convert import to_idl

    robot = load_robot_file(robot_path)
    robot = robot.model_copy(update={"imu": MeasurementSensor(topic="/imu/data", frame="imu")})
    config = ros2_config(stack_config("lidar-real-params", "easy"), str(robot_path))
    source = Ros2Source(config, robot)
    node = Ros2Node(dds_config, name="bad_robot")
    try:
        source.setup()
        clouds = node.publisher("/lidar/points", msgs.PointCloud2, SENSOR)
        imus = node.publisher("/imu/data", msgs.Imu, SENSOR)
        node.publisher("/ground_truth/odom", msgs.Image, SENSOR)  # the right topic under another type
        _wait(lambda: clouds.matched() > 0 and imus.matched() > 0, what="the source's readers")
        pts = np.ones((40, 3), np.float32)
        cloud = to_idl(encode_scan(LidarScan(1.0, "lidar", pts))[0][2], msgs.MESSAGE_TYPES)
        cloud.point_step = 64  # 40 points of 12 bytes do not hold 64-byte points
        clouds.publish(cloud)
        nan = ImuMeasurement(1.0, None, np.array([np.nan, 0.0, 0.0]), np.zeros(3), frame="imu")
        imus.publish(to_idl(encode_imu(nan)[0][2], msgs.MESSAGE_TYPES))
        subs = source.subscriptions
        _wait(lambda: subs["/lidar/points"].inbox.received and subs["/imu/data"].inbox.received)
        from stack.runtime.stage import Inputs

        assert not source.step(Inputs({}, 1.0, frozenset()), 1.0)
        topics = source.info()["topics"]
        assert topics["/lidar/points"]["dropped"] == {"bad_message": 1}
        assert topics["/imu/data"]["dropped"] == {"bad_message": 1}
        _wait(lambda: source.info()["type_mismatches"], what="discovery of the foreign type")
        assert source.info()["type_mismatches"] == [
            {
                "topic": "/ground_truth/odom",
                "ours": "nav_msgs/msg/Odometry",
                "theirs": "sensor_msgs/msg/Image",
            }
        ]
    finally:
        node.close()
        source.close()
