"""A live ROS 2 robot as the pipeline's source, over DDS: the same ``truth_state`` (the robot's own state
estimate: its Odometry, else tf odom -> base_link), ``scan``, ``frame``, ``imu``, ``odom`` and ``gnss``
topics as the replay source, plus ``slam_pose`` when the robot file names a SLAM system; a SLAM's map
points are projected into each camera frame (``CameraFrame.sparse``, mono's external sparse depth).

DDS readers run on DDS threads; each subscribed topic hands its messages to the stage through a
:class:`stack.runtime.inbox.TopicInbox` (the newest message; tf keeps a short queue, every message may carry
other edges), and :meth:`Ros2Source.step` converts and publishes what arrived, with the converters of
:mod:`stack.replay`. Every value is stamped with the runner time at which it was *received* (monotonic), so
the command gate's staleness checks judge arrival, not the robot's clock; the robot's clock (wall or
``/clock`` sim time) only orders tf lookups by header stamp.

Bad input never stops the stage: a message that does not convert (a PointCloud2 whose point step or size
contradicts its data, an image whose size disagrees with its CameraInfo, a non-finite Imu / Odometry /
NavSatFix, an unknown encoding, a scan without a pose) is dropped with a rate-limited log line naming topic
and reason, and counted per topic in :meth:`Ros2Source.info` (``/status``), next to each topic's receive
rate and age and the publishers discovery saw under another type name (DDS never matches those).

The loop is closed: the command gate's ``cmd`` reaches the robot through :mod:`stack.ros2.outputs`.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from stack.config import StackConfig
from stack.core import CameraFrame, Pose3D, RobotState, SparseDepthPoints
from stack.core.robot_file import RobotFile
from stack.localization.measurements import OdometryMeasurement
from stack.replay import (
    CameraModel,
    DepthImage,
    RecordingError,
    TransformError,
    TransformTree,
    Undistorter,
    camera_model_from_ros,
    decode_compressed_image,
    decode_image,
    decode_pointcloud2,
    imu_from_ros,
    navsat_from_ros,
    odometry_from_ros,
    pose_from_ros,
    stamp_seconds,
    transforms_from_ros,
)
from stack.ros2.binding import Ros2Binding
from stack.ros2.clock import RobotClock
from stack.runtime.inbox import TopicInbox
from stack.runtime.stage import Inputs, Stage
from stack.runtime.stages.robot_poses import (
    MapPointsUnavailable,
    NoSensorPose,
    fallback_intrinsics,
    map_points_in_frame,
    sensor_pose,
    state_from_tf,
)

log = logging.getLogger(__name__)

#: Roles a subscribed topic plays, in the order a step handles them (tf and calibration before the state,
#: the state before the sensors whose pose it gives).
ROLES = (
    "clock",
    "tf_static",
    "tf",
    "camera_info",
    "state",
    "odom",
    "slam_pose",
    "imu",
    "gnss",
    "depth",
    "scan",
    "map_points",
    "image",
)
#: tf messages kept between two steps (a step at 50 Hz sees a few per broadcaster).
TF_QUEUE = 200
#: How long (s) a topic's drop reason is not logged again (the count still grows).
LOG_INTERVAL_S = 5.0
#: Depth images kept for the frames of their stamps (a depth image may arrive before its frame).
DEPTH_KEPT = 5
#: How often (s) discovery is asked for type mismatches (info() is read by every /status).
MISMATCH_INTERVAL_S = 1.0


@dataclass
class _Subscription:
    topic: str
    msg_type: str
    roles: tuple[str, ...]
    inbox: TopicInbox


def image_type(topic: str) -> str:
    """``sensor_msgs/msg/CompressedImage`` for an image_transport ``.../compressed`` topic, else Image."""
    return "sensor_msgs/msg/CompressedImage" if topic.endswith("/compressed") else "sensor_msgs/msg/Image"


def subscription_plan(robot: RobotFile, *, use_sim_time: bool) -> dict[str, tuple[str, tuple[str, ...], str]]:
    """Topic -> (ROS 2 type name, roles, QoS profile name) for every input the robot file names, plus tf,
    tf_static and (``use_sim_time``) /clock. Sensors are best effort (a best-effort reader matches reliable
    and best-effort writers alike); tf is reliable as tf2's listener; tf_static is latched."""
    plan: dict[str, tuple[str, list[str], str]] = {}

    def add(topic: str | None, msg_type: str, role: str, qos: str = "SENSOR") -> None:
        if topic is None:
            return
        if topic in plan:
            if plan[topic][0] != msg_type:
                raise ValueError(
                    f"robot file {robot.name!r}: topic {topic} is named as {plan[topic][0]} and as {msg_type}"
                )
            plan[topic][1].append(role)
        else:
            plan[topic] = (msg_type, [role], qos)

    odometry = "nav_msgs/msg/Odometry"
    add(robot.state_topic, odometry, "state")
    if robot.odometry is not None:
        add(robot.odometry.topic, odometry, "odom")
    if robot.lidar is not None:
        add(robot.lidar.topic, "sensor_msgs/msg/PointCloud2", "scan")
    if robot.camera is not None:
        cam = robot.camera
        add(cam.topic, image_type(cam.topic), "image")
        add(cam.info_topic, "sensor_msgs/msg/CameraInfo", "camera_info")
        add(cam.depth_topic, "sensor_msgs/msg/Image", "depth")
        add(cam.map_points_topic, "sensor_msgs/msg/PointCloud2", "map_points")
    if robot.imu is not None:
        add(robot.imu.topic, "sensor_msgs/msg/Imu", "imu")
    if robot.gnss is not None:
        add(robot.gnss.topic, "sensor_msgs/msg/NavSatFix", "gnss")
    add(robot.slam_pose_topic, "geometry_msgs/msg/PoseWithCovarianceStamped", "slam_pose")
    add("/tf", "tf2_msgs/msg/TFMessage", "tf", "RELIABLE")
    add("/tf_static", "tf2_msgs/msg/TFMessage", "tf_static", "LATCHED")
    if use_sim_time:
        add("/clock", "rosgraph_msgs/msg/Clock", "clock")
    return {topic: (t, tuple(roles), q) for topic, (t, roles, q) in plan.items()}


class _DropLog:
    """Log the first drop of each (topic, kind), then at most one line per interval with the count since."""

    def __init__(self, interval_s: float) -> None:
        self.interval_s = interval_s
        self._last: dict[tuple[str, str], float] = {}
        self._suppressed: dict[tuple[str, str], int] = {}

    def __call__(self, topic: str, kind: str, reason: str) -> None:
        key, now = (topic, kind), time.monotonic()
        last = self._last.get(key)
        if last is not None and now - last < self.interval_s:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return
        more = self._suppressed.pop(key, 0)
        log.warning(
            "ros2: %s dropped (%s): %s%s",
            topic,
            kind,
            reason,
            f" (+{more} more since the last line)" if more else "",
        )
        self._last[key] = now


def _finite(*arrays: np.ndarray | None) -> bool:
    return all(a is None or bool(np.all(np.isfinite(a))) for a in arrays)


class Ros2Source(Stage):
    """Publishes the robot's inputs as they arrive over DDS (see the module docstring).

    ``binding``: the DDS node, message types and QoS profiles (default: a new participant on the robot
    file's ``dds`` configuration, created in :meth:`setup`); ``use_sim_time``: default the ``dds``
    configuration's."""

    name = "source"
    inputs = ()
    outputs = ("truth_state", "scan", "frame", "imu", "odom", "gnss", "slam_pose")

    def __init__(
        self,
        config: StackConfig,
        robot: RobotFile,
        *,
        binding: Ros2Binding | Callable[[], Ros2Binding] | None = None,
        use_sim_time: bool | None = None,
    ):
        super().__init__(config)
        self.robot = robot
        self._extrinsics = robot.extrinsics()
        self._binding_arg = binding
        self.binding: Ros2Binding | None = None
        self.use_sim_time = robot.dds.use_sim_time if use_sim_time is None else use_sim_time
        self.clock = RobotClock(self.use_sim_time)
        self.tf = TransformTree(tolerance_s=robot.ros2.tf_tolerance_s)
        self.cameras: dict[str, CameraModel] = {}
        self.undistorter = Undistorter()
        self.subscriptions: dict[str, _Subscription] = {}
        self.published: dict[str, int] = {}
        self.dropped: dict[str, dict[str, int]] = {}
        self.last_drop: str | None = None
        self._log = _DropLog(LOG_INTERVAL_S)
        self._state: RobotState | None = None
        self._state_stamp: float | None = None
        self._depth: dict[float, np.ndarray] = {}
        self._map_points: tuple[float, str, np.ndarray] | None = None  # newest SLAM points: stamp, frame, xyz
        self._delay: dict[str, float] = {}
        self._mismatches: list[tuple[str, str, str]] = []
        self._mismatch_checked = -np.inf

    # -- lifecycle --------------------------------------------------------------------------------
    def rate_hz(self) -> float:
        return self.config.runner.physics_hz

    def _make_binding(self) -> Ros2Binding:
        arg = self._binding_arg
        if isinstance(arg, Ros2Binding):
            return arg
        if arg is not None:
            return arg()
        from stack.ros2.binding import ros2_binding

        return ros2_binding(self.robot.dds, "offroad_nav")

    def setup(self) -> None:
        """Create the participant and the subscriptions (once: a restart after a failure keeps them)."""
        if self.binding is not None:
            return
        self.binding = self._make_binding()
        plan = subscription_plan(self.robot, use_sim_time=self.use_sim_time)
        for topic, (msg_type, roles, qos_name) in plan.items():
            tf = "tf" in roles or "tf_static" in roles
            inbox = TopicInbox(topic, msg_type, depth=TF_QUEUE if tf else 1)
            self.subscriptions[topic] = _Subscription(topic, msg_type, roles, inbox)
            self.binding.node.subscribe(
                topic,
                self.binding.types[msg_type],
                getattr(self.binding.qos, qos_name),
                self._receiver(inbox),
            )
        log.info("ros2 source: robot %s, %d topics subscribed: %s", self.robot.name, len(plan), sorted(plan))

    def _receiver(self, inbox: TopicInbox) -> Callable[[Any, float], None]:
        if inbox.topic == "/clock":

            def on_clock(msg: Any, mono: float) -> None:
                self.clock.on_clock(msg, mono)
                inbox.put(msg, mono)

            return on_clock
        return inbox.put

    def reset(self) -> None:
        """After a failure: forget the robot state and camera companions, keep participant and tf."""
        self._state = self._state_stamp = None
        self._depth.clear()
        self.setup()

    def close(self) -> None:
        """Leave the DDS domain (the node of a binding this stage created)."""
        if self.binding is not None and not isinstance(self._binding_arg, Ros2Binding):
            self.binding.node.close()
        self.binding = None

    # -- drops ------------------------------------------------------------------------------------
    def drop(self, topic: str, kind: str, reason: str) -> None:
        """Count and log (rate-limited) one message dropped from ``topic``."""
        per = self.dropped.setdefault(topic, {})
        per[kind] = per.get(kind, 0) + 1
        self.last_drop = f"{topic}: {kind}: {reason}"
        self._log(topic, kind, reason)

    # -- work -------------------------------------------------------------------------------------
    def step(self, inputs: Inputs, t: float) -> dict[str, Any] | None:
        now = time.monotonic()
        out: dict[str, Any] = {}
        arrived = [(s, r) for s in self.subscriptions.values() for r in s.inbox.take()]
        for role in ROLES:
            for sub, item in arrived:
                if role not in sub.roles:
                    continue
                rt = t - max(0.0, now - item.mono)
                try:
                    self._note_delay(sub.topic, item.msg, item.mono)
                    self._handle(role, sub.topic, item.msg, rt, out)
                except RecordingError as e:
                    self.drop(sub.topic, e.kind, e.reason)
                except (AttributeError, TypeError, ValueError, IndexError) as e:  # a malformed message
                    self.drop(sub.topic, "bad_message", f"{type(e).__name__}: {e}")
        for k in out:
            self.published[k] = self.published.get(k, 0) + 1
        return out or None

    def _handle(self, role: str, topic: str, msg: Any, rt: float, out: dict[str, Any]) -> None:
        r = self.robot
        if role == "clock":
            return
        if role in ("tf", "tf_static"):
            batch = transforms_from_ros(msg, static=role == "tf_static")
            self.tf.add_batch(batch)
            if role == "tf" and r.state_topic is None:
                self._state_from_tf(batch, rt, out)
        elif role == "camera_info":
            model = camera_model_from_ros(msg, topic)
            self.cameras[model.frame] = model
        elif role in ("state", "odom", "slam_pose"):
            self._odometry(role, topic, msg, rt, out)
        elif role == "imu":
            m = imu_from_ros(msg)
            if not _finite(m.orientation, m.angular_velocity, m.linear_acceleration):
                raise RecordingError(
                    topic, m.t, "non-finite orientation, rate or acceleration", "bad_message"
                )
            out["imu"] = replace(m, t=rt)
        elif role == "gnss":
            g = navsat_from_ros(msg)
            if not _finite(np.array([g.latitude, g.longitude, g.altitude]), g.cov):
                raise RecordingError(
                    topic, g.t, "non-finite latitude, longitude, altitude or covariance", "bad_message"
                )
            out["gnss"] = replace(g, t=rt)
        elif role == "depth":
            d = decode_image(msg, topic)
            if isinstance(d, DepthImage):
                self._depth[d.t] = d.depth  # until the frame of the same stamp arrives
                while len(self._depth) > DEPTH_KEPT:
                    self._depth.pop(next(iter(self._depth)))
        elif role == "scan":
            cloud = decode_pointcloud2(msg, topic)
            pose = self._sensor_pose(cloud.scan.frame, cloud.scan.t, topic)
            if pose is not None:
                out["scan"] = replace(cloud.scan, t=rt, sensor_pose=pose)
        elif role == "map_points":
            cloud = decode_pointcloud2(msg, topic)
            self._map_points = (cloud.scan.t, cloud.scan.frame, np.asarray(cloud.scan.points, np.float64))
        elif role == "image":
            frame = self._frame(topic, msg)
            if frame is not None:
                live = replace(frame, t=rt)
                out["frame"] = replace(live, sparse=self._sparse_for(live, frame.t))

    def _sparse_for(self, frame: CameraFrame, stamp: float) -> SparseDepthPoints | None:
        """The newest SLAM map points projected into ``frame`` (header stamp ``stamp``; see
        :func:`map_points_in_frame`); unusable ones count as a drop of the map points topic."""
        try:
            return map_points_in_frame(
                self.tf,
                self.robot,
                frame,
                self._map_points,
                stamp=stamp,
                max_depth=self.config.perception.mono.max_depth,
            )
        except MapPointsUnavailable as e:
            self.drop(self.robot.camera.map_points_topic, e.kind, e.reason)
            return None

    def _note_delay(self, topic: str, msg: Any, mono: float) -> None:
        """How far the message's header stamp lies behind the robot clock at its receipt."""
        if hasattr(msg, "header"):
            robot_now = self.clock.at(mono)
            if robot_now is not None:
                self._delay[topic] = robot_now - stamp_seconds(msg)

    def _odometry(self, role: str, topic: str, msg: Any, rt: float, out: dict[str, Any]) -> None:
        r = self.robot
        if role == "slam_pose":
            pose = pose_from_ros(msg.pose.pose)
            cov = np.asarray(msg.pose.covariance, dtype=float).reshape(6, 6)
            if not _finite(pose.matrix(), cov):
                raise RecordingError(
                    topic, stamp_seconds(msg), "non-finite pose or covariance", "bad_message"
                )
            out["slam_pose"] = OdometryMeasurement(
                rt, pose, None, cov, None, str(msg.header.frame_id).lstrip("/"), r.base_frame
            )
            return
        m = odometry_from_ros(msg)
        if not _finite(m.pose.matrix(), m.twist):
            raise RecordingError(topic, m.t, "non-finite pose or twist", "bad_message")
        if role == "state":
            self._state = RobotState(rt, m.pose, float(m.twist[0]), float(m.twist[5]), r.odom_frame)
            self._state_stamp = m.t
            out["truth_state"] = self._state
        else:
            out["odom"] = replace(m, t=rt)

    def _state_from_tf(self, batch: Any, rt: float, out: dict[str, Any]) -> None:
        """The robot state from tf odom -> base_link (speeds from the previous pose), when this batch moved
        the base."""
        r = self.robot
        if not any(tf.child == r.base_frame for tf in batch.transforms):
            return
        try:
            self._state = state_from_tf(
                self.tf, r, batch.t, rt=rt, prev=self._state, prev_stamp=self._state_stamp
            )
        except TransformError as e:
            self.drop("/tf", "missing_transform", e.reason)
            return
        self._state_stamp = batch.t
        out["truth_state"] = self._state

    def _frame(self, topic: str, msg: Any) -> CameraFrame | None:
        """Decode and calibrate one image: its CameraInfo's model (the sizes must agree; undistorted when
        the model has distortion), else the robot file's fallback intrinsics scaled to the image."""
        frame_id = str(msg.header.frame_id).lstrip("/")
        model = self.cameras.get(frame_id)
        stamp = stamp_seconds(msg)
        compressed = topic.endswith("/compressed")
        if (
            model is not None
            and not compressed
            and (int(msg.width), int(msg.height)) != (model.width, model.height)
        ):
            raise RecordingError(
                topic,
                stamp,
                f"image {msg.width}x{msg.height} but CameraInfo {model.width}x{model.height}",
                "bad_message",
            )
        decode = decode_compressed_image if compressed else decode_image
        img = decode(msg, topic, model.intrinsics() if model is not None else None)
        if not isinstance(img, CameraFrame):
            raise RecordingError(
                topic, stamp, f"a depth image on the camera topic ({msg.encoding!r})", "bad_message"
            )
        if model is not None:
            img = self.undistorter.undistort(img, model, topic)  # checks a compressed image's size too
        else:
            img = fallback_intrinsics(img, self.robot)
        pose = self._sensor_pose(img.frame, img.t, topic)
        if pose is None:
            return None
        depth = self._depth.get(img.t)
        return replace(
            img,
            sensor_pose=pose,
            depth=np.where(np.isnan(depth), np.inf, depth) if depth is not None else None,
        )

    def _sensor_pose(self, frame: str, stamp: float, topic: str) -> Pose3D | None:
        """The sensor in odom at ``stamp``: tf odom -> sensor, else the robot state times base -> sensor (tf,
        else the robot file's mount); None (the message dropped as ``missing_transform``) otherwise."""
        try:
            return sensor_pose(
                self.tf, self.robot, frame, stamp, state=self._state, extrinsics=self._extrinsics
            )
        except NoSensorPose as e:
            self.drop(topic, "missing_transform", e.reason)
            return None

    # -- status -----------------------------------------------------------------------------------
    def type_mismatches(self) -> list[dict[str, str]]:
        """Publishers discovery saw on a subscribed topic under another type name (checked at most once a
        second): ``topic``, ``ours``, ``theirs``."""
        now = time.monotonic()
        if self.binding is not None and now - self._mismatch_checked >= MISMATCH_INTERVAL_S:
            self._mismatch_checked = now
            self._mismatches = [tuple(m) for m in self.binding.node.type_mismatches()]
        return [{"topic": a, "ours": b, "theirs": c} for a, b, c in self._mismatches]

    def _timeout(self, roles: tuple[str, ...]) -> float | None:
        to = self.robot.timeouts
        for role, value in (
            ("scan", to.lidar_s),
            ("image", to.camera_s),
            ("state", to.state_s),
            ("imu", to.imu_s),
            ("gnss", to.gnss_s),
        ):
            if role in roles:
                return value
        return None

    def topics(self) -> dict[str, dict[str, Any]]:
        """Per subscribed topic: type, receive rate (Hz), messages received, seconds since the newest,
        ``stale`` (older than the robot file's timeout for that input), drops by reason, and the header
        stamp's delay behind the robot clock at receipt."""
        now = time.monotonic()
        table = {}
        for topic, sub in self.subscriptions.items():
            box = sub.inbox
            age = box.age_s(now)
            timeout = self._timeout(sub.roles)
            delay = self._delay.get(topic)
            table[topic] = {
                "type": sub.msg_type,
                "rate_hz": round(box.rate_hz(now), 2),
                "received": box.received,
                "age_s": None if age is None else round(age, 3),
                "stale": None if timeout is None else (age is None or age > timeout),
                "dropped": dict(self.dropped.get(topic, {})),
                "delay_s": None if delay is None else round(delay, 4),
            }
        return table

    def info(self) -> dict[str, Any]:
        topics = self.topics()
        return {
            "kind": "ros2",
            "robot": self.robot.name,
            "use_sim_time": self.use_sim_time,
            "robot_time": self.clock.now(),
            "topics": topics,
            "stale": sorted(t for t, row in topics.items() if row["stale"]),
            "dropped": sum(sum(list(d.values())) for d in list(self.dropped.values())),  # a step may add
            "last_drop": self.last_drop,
            "type_mismatches": self.type_mismatches(),
            "published": dict(self.published),
        }


def ros2_config(config: StackConfig, robot: str) -> StackConfig:
    """``config`` with ``source.kind = ros2`` on robot file ``robot`` and the file's body as
    ``config.robot`` (planner limits lowered to it). Raises :class:`stack.core.robot_file.RobotFileError` or
    pydantic's ``ValidationError``."""
    from stack.core.source_config import SourceConfig
    from stack.runtime.stages.replay_source import robot_source_config

    return robot_source_config(config, SourceConfig(kind="ros2", robot=str(robot)))
