"""Poses a source derives from a robot's tf tree and robot file (shared by the replay and the live ROS 2
sources): the robot state from tf ``odom -> base_link``, a sensor's pose in odom, a camera's fallback
intrinsics, and a SLAM's map points projected into an image."""

from __future__ import annotations

from dataclasses import replace
from typing import Literal

import numpy as np

from stack.core import (
    CameraFrame,
    CameraIntrinsics,
    Pose3D,
    RobotState,
    SparseDepthPoints,
    invert_transform,
    transform_points,
)
from stack.core.robot_file import RobotFile
from stack.perception.mono.sparse import project_points
from stack.replay import TransformError, TransformTree


class NoSensorPose(LookupError):
    """Neither the tf tree nor the robot state and mount give a sensor's pose: ``reason`` says why."""

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(reason)


class MapPointsUnavailable(LookupError):
    """A SLAM's map points cannot be used for a frame: ``kind`` says why (``stale``: older than the robot
    file's ``map_points_max_age_s``; ``missing_transform``: no transform reaches them), ``reason`` in
    words."""

    def __init__(self, kind: Literal["stale", "missing_transform"], reason: str) -> None:
        self.kind = kind
        self.reason = reason
        super().__init__(reason)


def state_from_tf(
    tf: TransformTree,
    robot: RobotFile,
    stamp: float,
    *,
    rt: float,
    prev: RobotState | None,
    prev_stamp: float | None,
) -> RobotState:
    """The robot state at tf time ``stamp`` (published at runner time ``rt``): the pose from tf odom ->
    base_link, forward speed and yaw rate from the previous state (stamped ``prev_stamp``). Raises
    :class:`TransformError`."""
    pose = Pose3D.from_matrix(tf.lookup(robot.odom_frame, robot.base_frame, stamp))
    v = omega = 0.0
    if prev is not None and prev_stamp is not None and stamp > prev_stamp:
        dt = stamp - prev_stamp
        c, s = np.cos(prev.pose.yaw), np.sin(prev.pose.yaw)
        v = ((pose.x - prev.pose.x) * c + (pose.y - prev.pose.y) * s) / dt
        omega = float(np.angle(np.exp(1j * (pose.yaw - prev.pose.yaw)))) / dt
    return RobotState(rt, pose, float(v), float(omega), robot.odom_frame)


def sensor_pose(
    tf: TransformTree,
    robot: RobotFile,
    frame: str,
    stamp: float,
    *,
    state: RobotState | None,
    extrinsics: dict[str, np.ndarray],
    tree_name: str = "tf",
) -> Pose3D:
    """Sensor ``frame`` in odom at ``stamp``: tf odom -> frame, else the robot state times base_link ->
    frame (tf, else ``extrinsics``, the robot file's mounts). Raises :class:`NoSensorPose`; ``tree_name``
    names the tree in its reason."""
    try:
        return Pose3D.from_matrix(tf.lookup(robot.odom_frame, frame, stamp))
    except TransformError as e:
        reason = e.reason
    if state is None:
        raise NoSensorPose(f"no robot state yet ({reason})")
    try:
        T_base = tf.lookup(robot.base_frame, frame, stamp)
    except TransformError:
        T_base = extrinsics.get(frame)
    if T_base is None:
        raise NoSensorPose(
            f"frame {frame!r} is neither in {tree_name} nor in robot file {robot.name!r} ({reason})"
        )
    return Pose3D.from_matrix(state.pose.matrix() @ T_base)


def fallback_intrinsics(frame: CameraFrame, robot: RobotFile) -> CameraFrame:
    """``frame`` with the robot file's camera intrinsics scaled to its size (unchanged without them)."""
    cam = robot.camera
    if cam is None or cam.intrinsics is None:
        return frame
    k = cam.intrinsics
    h, w = frame.rgb.shape[:2]
    sx, sy = w / k.width, h / k.height
    return replace(
        frame,
        intrinsics=CameraIntrinsics(
            fx=k.fx * sx, fy=k.fy * sy, cx=k.cx * sx, cy=k.cy * sy, width=w, height=h
        ),
    )


def map_points_in_frame(
    tf: TransformTree,
    robot: RobotFile,
    frame: CameraFrame,
    points: tuple[float, str, np.ndarray] | None,
    *,
    stamp: float,
    max_depth: float,
) -> SparseDepthPoints | None:
    """A SLAM's newest map points ``(stamp, frame_id, xyz (N, 3))`` projected into camera ``frame``
    (whose ``sensor_pose`` is set; the image's header stamp ``stamp``): moved into the optical frame
    through ``tf`` at ``stamp`` (tf time), points in ``odom`` through the frame's own pose when the tree
    does not connect them. None when the robot file names no map points topic or none have arrived;
    raises :class:`MapPointsUnavailable` when they are too old or no transform reaches them."""
    cam = robot.camera
    if cam is None or cam.map_points_topic is None or points is None:
        return None
    points_stamp, points_frame, xyz = points
    if stamp - points_stamp > cam.map_points_max_age_s:
        raise MapPointsUnavailable("stale", f"points {stamp - points_stamp:.2f} s old")
    if points_frame == frame.frame:
        T = np.eye(4)
    else:
        try:
            T = tf.lookup(frame.frame, points_frame, stamp)
        except TransformError as e:
            if points_frame != robot.odom_frame or frame.sensor_pose is None:
                raise MapPointsUnavailable("missing_transform", e.reason) from None
            T = invert_transform(frame.sensor_pose.matrix())
    pts = transform_points(T, xyz)
    return project_points(frame.t, pts, frame.intrinsics, max_depth=max_depth, source="slam")
