"""The ROS 2 outputs with a fake DDS node: cmd_vel at a fixed rate, clamped to the robot's velocity and
acceleration limits and zero at once when the gate says zero or its command is late; costmaps in Nav2's
occupancy values, paths, goal and diagnostics; the optional goal input through the given goal callable."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from stack.core import Costmap, VelocityCommand
from stack.core.robot_file import SIM_ROBOT_FILE, load_robot_file
from stack.recording.navigation import NAV2_OCCUPANCY
from stack.recording.schemas import T, header
from stack.ros2.binding import Ros2Binding
from stack.ros2.convert import to_idl
from stack.ros2.outputs import Ros2Outputs, limit_acceleration
from stack.runtime.goal_validation import GoalRejected
from stack.runtime.snapshots import GlobalPlanSnapshot, MapSnapshot
from tests.stack.runtime.ros2_fakes import QOS, FakeNode, M, fake_binding

ROBOT = load_robot_file(SIM_ROBOT_FILE)


class _Clock:
    """A monotonic clock the test steps by hand."""

    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def _outputs(robot=ROBOT, **kw):
    binding, node = fake_binding()
    return Ros2Outputs(robot, binding=binding, use_sim_time=False, **kw), node


def _cmd(out, v, omega, reason="tracking", t=1.0):
    out.on_publish("cmd", VelocityCommand(t, v, omega, reason), t)


def test_publishers_have_ros2_types_and_qos():
    out, node = _outputs()
    assert node.pubs["/cmd_vel"][:2] == (M["geometry_msgs/msg/Twist"], "COMMAND")
    assert node.pubs["/local_costmap/costmap"][:2] == (M["nav_msgs/msg/OccupancyGrid"], "LATCHED")
    assert node.pubs["/global_costmap/costmap"][:2] == (M["nav_msgs/msg/OccupancyGrid"], "LATCHED")
    assert node.pubs["/plan"][:2] == (M["nav_msgs/msg/Path"], "RELIABLE")
    assert node.pubs["/local_plan"][:2] == (M["nav_msgs/msg/Path"], "RELIABLE")
    assert node.pubs["/diagnostics"][:2] == (M["diagnostic_msgs/msg/DiagnosticArray"], "RELIABLE")
    assert "/goal_pose" not in node.subs  # the goal input is off by default


def test_command_ramps_with_the_acceleration_limit_clamps_and_stops_at_once():
    clock = _Clock()
    out, node = _outputs(monotonic=clock)
    robot = ROBOT.robot
    vs = []
    for _ in range(200):
        _cmd(out, 50.0, 0.0)  # the gate keeps asking for more than the robot can do
        vs.append(out.publish_command().v)
        clock.t += 0.05
    sent = node.sent("/cmd_vel")
    assert len(sent) == 200 and sent[0].linear.x == vs[0]
    assert vs[0] == pytest.approx(robot.max_acc_linear * 0.05)  # the first period from rest
    assert np.all(np.diff(vs) <= robot.max_acc_linear * 0.05 + 1e-9)
    assert max(vs) == pytest.approx(robot.max_vel_forward)  # clamped to the velocity limit
    _cmd(out, 0.0, 0.0, "stale_state")
    stop = out.publish_command()
    assert (stop.v, stop.omega, stop.reason) == (0.0, 0.0, "stale_state")  # no braking ramp on a stop
    assert node.sent("/cmd_vel")[-1].linear.x == 0.0


def test_a_late_or_missing_command_publishes_zero():
    clock = _Clock()
    out, node = _outputs(monotonic=clock)
    assert out.publish_command().reason == "no_command"
    _cmd(out, 0.1, 0.05)
    clock.t += 0.05
    assert out.publish_command().v == pytest.approx(0.1)  # within one period's acceleration
    clock.t += ROBOT.ros2.cmd_timeout_s + 0.01
    late = out.publish_command()
    assert (late.v, late.omega, late.reason) == (0.0, 0.0, "command_timeout")
    assert node.sent("/cmd_vel")[-1].linear.x == 0.0 and node.sent("/cmd_vel")[-1].angular.z == 0.0


def test_limit_acceleration_reverses_through_zero():
    robot = ROBOT.robot
    v, w = limit_acceleration(-1.0, 0.0, (1.0, 0.0), 0.1, robot)
    assert v == pytest.approx(-robot.max_acc_linear * 0.1)  # braking is free, the reverse ramps from 0
    assert limit_acceleration(0.3, -0.2, (1.0, -1.0), 0.1, robot) == (0.3, -0.2)


def test_twist_stamped_when_the_robot_file_asks():
    robot = ROBOT.model_copy(update={"ros2": ROBOT.ros2.model_copy(update={"cmd_vel_stamped": True})})
    out, node = _outputs(robot)
    assert node.pubs["/cmd_vel"][0] is M["geometry_msgs/msg/TwistStamped"]
    _cmd(out, 0.1, 0.0)
    out.publish_command()
    msg = node.sent("/cmd_vel")[-1]
    assert msg.header.frame_id == "base_link" and msg.twist.linear.x == pytest.approx(0.1)
    assert abs(msg.header.stamp.sec - time.time()) < 5  # wall clock without use_sim_time


def _costmap(t=2.0):
    data = np.array([[0, 1, 128], [252, 253, 254], [255, 0, 0]], dtype=np.uint8)
    return Costmap(t, "odom", data, 0.2, (-1.0, 3.0))


class _Output:
    def __init__(self, cm):
        self.local_inflated = cm
        self.global_ = cm


def test_costmaps_in_nav2_values_once_per_map_and_at_most_map_rate():
    out, node = _outputs()
    cm = _costmap()
    out.on_publish("map", MapSnapshot(2.0, _Output(cm), {}, 1), 2.0)
    now = time.monotonic()
    out.publish_others(now)
    out.publish_others(now + 1.0)  # the same map is not sent again
    (grid,) = node.sent("/local_costmap/costmap")
    assert grid.data.dtype == np.int8
    np.testing.assert_array_equal(grid.data, NAV2_OCCUPANCY[cm.data].reshape(-1))
    assert list(grid.data[:6]) == [0, 1, NAV2_OCCUPANCY[128], 98, 99, 100] and grid.data[6] == -1
    assert (grid.info.width, grid.info.height, grid.info.resolution) == (3, 3, pytest.approx(0.2))
    assert (grid.info.origin.position.x, grid.info.origin.position.y) == (-1.0, 3.0)
    assert len(node.sent("/global_costmap/costmap")) == 1
    out.on_publish("map", MapSnapshot(2.1, _Output(_costmap(2.1)), {}, 1), 2.1)
    out.publish_others(now + 0.9 / ROBOT.ros2.map_rate_hz)  # within 1 / map_rate_hz of the last one
    assert len(node.sent("/local_costmap/costmap")) == 1
    out.publish_others(now + 1.0 / ROBOT.ros2.map_rate_hz)
    assert len(node.sent("/local_costmap/costmap")) == 2


def test_global_plan_as_path_and_diagnostics_from_runner_stats():
    stats = {"mapping": {"state": "running", "hz": 4.9, "latency_ms": 31.5, "rate_hz": 5.0, "topics": {}}}
    out, node = _outputs(stats=lambda: stats)
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    out.on_publish("global_plan", GlobalPlanSnapshot(3.0, "g1", path), 3.0)
    out.publish_others()
    (msg,) = node.sent("/plan")
    assert [(p.pose.position.x, p.pose.position.y) for p in msg.poses] == [(0, 0), (1, 0), (1, 1)]
    assert msg.header.frame_id == "odom"
    (diag,) = node.sent("/diagnostics")
    (status,) = diag.status
    values = {kv.key: kv.value for kv in status.values}
    assert status.name == "mapping" and status.level == 0
    assert values == {"state": "running", "hz": "4.9", "latency_ms": "31.5", "rate_hz": "5"}


def test_goal_input_goes_through_the_goal_callable_and_counts_refusals():
    robot = ROBOT.model_copy(update={"ros2": ROBOT.ros2.model_copy(update={"goal_input": True})})
    calls = []

    def goals(x, y, frame):
        if x > 100:
            raise GoalRejected("x", f"{x:g} is outside the global map")
        calls.append((x, y, frame))
        return "g1"

    out, node = _outputs(robot, goals=goals)
    assert node.subs["/goal_pose"][:2] == (M["geometry_msgs/msg/PoseStamped"], "RELIABLE")
    PS, Pose, Pt, Q = (
        M["geometry_msgs/msg/PoseStamped"],
        M["geometry_msgs/msg/Pose"],
        M["geometry_msgs/msg/Point"],
        M["geometry_msgs/msg/Quaternion"],
    )

    def goal(x, frame="map"):
        return PS(
            header=header(1.0, frame),
            pose=Pose(position=Pt(x=x, y=2.0, z=0.0), orientation=Q(x=0, y=0, z=0, w=1)),
        )

    node.deliver("/goal_pose", goal(5.0))
    node.deliver("/goal_pose", goal(500.0))
    node.deliver("/goal_pose", goal(5.0, frame="base_link"))
    assert calls == [(5.0, 2.0, "map")]
    assert out.info()["goal_input"]["accepted"] == 1 and out.info()["goal_input"]["rejected"] == 2
    assert "base_link" in out.info()["goal_input"]["last_rejection"]
    out.goal_gate = lambda: "not armed"
    node.deliver("/goal_pose", goal(5.0))
    assert len(calls) == 1 and out.info()["goal_input"]["last_rejection"] == "not armed"


def test_thread_publishes_at_the_fixed_rate_and_ends_on_zero():
    out, node = _outputs()
    _cmd(out, 0.2, 0.0)
    out.start()
    try:
        deadline = time.monotonic() + 5.0
        while len(node.sent("/cmd_vel")) < 6 and time.monotonic() < deadline:
            _cmd(out, 0.2, 0.0)
            time.sleep(0.02)
    finally:
        out.stop()
    sent = node.sent("/cmd_vel")
    assert len(sent) >= 6
    assert sent[-1].linear.x == 0.0  # the last word on stop is zero
    assert any(m.linear.x > 0 for m in sent)


def test_a_stop_while_moving_is_published_at_once_not_on_the_next_period():
    slow = ROBOT.model_copy(update={"ros2": ROBOT.ros2.model_copy(update={"cmd_rate_hz": 5.0})})
    out, node = _outputs(slow)
    period = 1.0 / slow.ros2.cmd_rate_hz
    out.start()
    try:
        deadline = time.monotonic() + 10.0
        while not any(m.linear.x > 0 for m in node.sent("/cmd_vel")):
            assert time.monotonic() < deadline, "no moving command published"
            _cmd(out, 0.3, 0.0)
            time.sleep(0.01)
        sent_moving = len(node.sent("/cmd_vel"))
        t_stop = time.monotonic()
        _cmd(out, 0.0, 0.0, "disarmed")
        while node.sent("/cmd_vel")[-1].linear.x != 0.0:
            assert time.monotonic() < deadline, "no zero published"
            time.sleep(0.002)
        waited = time.monotonic() - t_stop
        sent = node.sent("/cmd_vel")
        _cmd(out, 0.0, 0.0, "disarmed")  # a zero while stopped waits for its period as usual
        time.sleep(period / 4)
        assert len(node.sent("/cmd_vel")) == len(sent)
    finally:
        out.stop()
    assert waited < period / 2, waited
    assert sent[sent_moving:] and all(m.linear.x == 0.0 for m in sent[sent_moving:])


def _wait(cond, what, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.002)


def test_a_changed_command_is_published_at_once_and_a_repeat_waits_for_its_period():
    slow = ROBOT.model_copy(update={"ros2": ROBOT.ros2.model_copy(update={"cmd_rate_hz": 5.0})})
    out, node = _outputs(slow)
    period = 1.0 / slow.ros2.cmd_rate_hz
    out.start()
    try:
        _wait(lambda: node.sent("/cmd_vel"), "the first cmd_vel")
        t_new = time.monotonic()
        _cmd(out, 0.3, 0.05)  # the gate asks for a new velocity just after a period began
        _wait(lambda: node.sent("/cmd_vel")[-1].linear.x > 0.0, "the new velocity")
        waited = time.monotonic() - t_new
        n = len(node.sent("/cmd_vel"))
        _cmd(out, 0.3, 0.05)  # the same velocity again is no news: it goes out on the period
        time.sleep(period / 4)
        repeats = len(node.sent("/cmd_vel")) - n
    finally:
        out.stop()
    assert waited < period / 2, waited
    assert repeats == 0


class _HeldGrids(FakeNode):
    """A fake node whose local costmap publisher holds every publish until ``release`` is set."""

    def __init__(self) -> None:
        super().__init__()
        self.entered, self.release = threading.Event(), threading.Event()

    def publisher(self, topic, msg_type, qos):
        pub = super().publisher(topic, msg_type, qos)
        if topic == ROBOT.ros2.local_costmap_topic:
            send = pub.publish

            def held(msg):
                self.entered.set()
                self.release.wait(20.0)
                send(msg)

            pub.publish = held
        return pub


def test_cmd_vel_and_a_stop_go_out_while_a_costmap_is_being_published():
    node = _HeldGrids()
    out = Ros2Outputs(ROBOT, binding=Ros2Binding(node, M, QOS), use_sim_time=False)
    out.start()
    try:
        out.on_publish("map", MapSnapshot(2.0, _Output(_costmap()), {}, 1), 2.0)
        _wait(node.entered.is_set, "the costmap's publish to begin")
        _cmd(out, 0.3, 0.0)
        _wait(lambda: node.sent("/cmd_vel")[-1].linear.x > 0.0, "a moving cmd_vel behind the held costmap")
        _cmd(out, 0.0, 0.0, "disarmed")
        _wait(lambda: node.sent("/cmd_vel")[-1].linear.x == 0.0, "the stop behind the held costmap")
        assert node.sent("/local_costmap/costmap") == []  # all of it while the costmap was still held
    finally:
        node.release.set()
        out.stop()
    assert len(node.sent("/local_costmap/costmap")) == 1


def test_to_idl_copies_nested_fields_and_keeps_byte_arrays_numpy():
    odom = T["nav_msgs/msg/Odometry"](
        header=header(1.5, "odom"),
        child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=1.0, y=2.0, z=3.0),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            ),
            covariance=np.arange(36, dtype=float),
        ),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](
                linear=T["geometry_msgs/msg/Vector3"](x=0.5, y=0.0, z=0.0),
                angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.1),
            ),
            covariance=np.zeros(36),
        ),
    )
    copy = to_idl(odom, M)
    assert copy is not odom and copy.pose.pose.position.z == 3.0
    assert copy.pose.covariance == list(range(36))  # float arrays become lists
    grid = to_idl(
        T["nav_msgs/msg/OccupancyGrid"](
            header=header(0.0, "odom"),
            info=T["nav_msgs/msg/MapMetaData"](
                map_load_time=header(0.0, "").stamp,
                resolution=0.1,
                width=2,
                height=1,
                origin=odom.pose.pose,
            ),
            data=np.array([-1, 100], np.int8),
        ),
        M,
    )
    assert isinstance(grid.data, np.ndarray) and grid.data.dtype == np.int8


def test_an_empty_band_is_an_empty_path_and_a_bad_value_does_not_stop_the_others():
    from types import SimpleNamespace

    from stack.runtime.snapshots import LocalPlanSnapshot

    out, node = _outputs(stats=lambda: {"command": {"state": "running"}})
    band = SimpleNamespace(trajectory=np.zeros((0, 3)))
    out.on_publish("local_plan", LocalPlanSnapshot(1.0, "g1", band), 1.0)
    out.on_publish("map", MapSnapshot(1.0, _Output(object()), {}, 1), 1.0)  # not a costmap
    out.publish_others()
    (path,) = node.sent("/local_plan")
    assert path.poses == []
    assert node.sent("/local_costmap/costmap") == [] and out.info()["failures"]["local_costmap"] == 1
    assert len(node.sent("/diagnostics")) == 1


def test_the_goal_is_published_when_it_changes_not_with_its_progress():
    from stack.runtime.snapshots import GoalStatus

    out, node = _outputs()
    for d in (5.0, 4.0, 3.0):
        out.on_publish(
            "goal", GoalStatus("g1", 6.0, 1.0, "map", 1.0, "active", 2.0, distance_remaining=d), 2.5
        )
        out.publish_others()
    out.on_publish("goal", GoalStatus("g2", -3.0, 0.5, "odom", 1.0, "active", 4.0), 4.0)
    out.publish_others()
    sent = node.sent("/offroad_nav/goal")
    assert [(m.header.frame_id, m.pose.position.x, m.pose.position.y) for m in sent] == [
        ("map", 6.0, 1.0),
        ("odom", -3.0, 0.5),
    ]


def test_stamps_follow_the_runner_clock_not_the_arrival_of_a_late_value():
    clock = _Clock()
    exact, _ = _outputs(runner_clock=lambda: clock.t - 995.0, monotonic=clock)  # runner t0 = 995 (mono)
    guessed, _ = _outputs(monotonic=clock)
    clock.t += 0.3  # a value of runner time 5.0 arrives 0.3 s after it was made
    for out in (exact, guessed):
        _cmd(out, 0.1, 0.0, t=5.0)
    assert exact.robot_time(5.0) == pytest.approx(exact.clock.at(1000.0), abs=1e-3)
    assert guessed.robot_time(5.0) == pytest.approx(guessed.clock.at(1000.3), abs=1e-3)
