"""The stack's input types -> ROS 2 messages (PointCloud2, Image + CameraInfo, Imu, Odometry, NavSatFix,
TFMessage). Each encoder returns ``[(suffix, msgtype, message), ...]``: the message for the topic itself
(suffix ``""``) and any companions published under ``topic + suffix``."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from stack.core import CameraFrame, LidarScan, Pose3D, RobotState, matrix_to_quat
from stack.localization.measurements import GnssFix, ImuMeasurement, OdometryMeasurement
from stack.recording.schemas import T, header, point, quaternion, vector3
from stack.replay.types import DecodedCloud, DepthImage, StampedTransform, TransformBatch

Encoded = tuple[str, str, object]

_FLOAT32, _UINT8 = 7, 2


def pose_msg(pose: Pose3D) -> object:
    """geometry_msgs/Pose of a :class:`Pose3D`."""
    q = matrix_to_quat(pose.rotation())
    return T["geometry_msgs/msg/Pose"](position=point((pose.x, pose.y, pose.z)), orientation=quaternion(q))


def encode_scan(value: LidarScan | DecodedCloud) -> list[Encoded]:
    """PointCloud2 with float32 x, y, z (+ float32 ``intensity`` and uint8 ``label`` when known), dense,
    unorganised (height 1), little-endian."""
    scan = value.scan if isinstance(value, DecodedCloud) else value
    intensity = value.intensity if isinstance(value, DecodedCloud) else None
    names, formats = ["x", "y", "z"], ["<f4", "<f4", "<f4"]
    if intensity is not None:
        names.append("intensity")
        formats.append("<f4")
    if scan.labels is not None:
        names.append("label")
        formats.append("u1")
    dtype = np.dtype({"names": names, "formats": formats})
    pts = np.asarray(scan.points, dtype=np.float32).reshape(-1, 3)
    rec = np.empty(len(pts), dtype=dtype)
    rec["x"], rec["y"], rec["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
    if intensity is not None:
        rec["intensity"] = intensity
    if scan.labels is not None:
        rec["label"] = scan.labels
    PF = T["sensor_msgs/msg/PointField"]
    fields = [
        PF(name=n, offset=dtype.fields[n][1], datatype=_UINT8 if n == "label" else _FLOAT32, count=1)
        for n in names
    ]
    msg = T["sensor_msgs/msg/PointCloud2"](
        header=header(scan.t, scan.frame),
        height=1,
        width=len(pts),
        fields=fields,
        is_bigendian=False,
        point_step=dtype.itemsize,
        row_step=dtype.itemsize * len(pts),
        data=np.frombuffer(rec.tobytes(), dtype=np.uint8),
        is_dense=True,
    )
    return [("", "sensor_msgs/msg/PointCloud2", msg)]


def image_msg(t: float, frame: str, pixels: np.ndarray, encoding: str) -> object:
    """sensor_msgs/Image of an (H, W[, C]) array (rows packed, little-endian)."""
    arr = np.ascontiguousarray(pixels)
    h, w = arr.shape[:2]
    return T["sensor_msgs/msg/Image"](
        header=header(t, frame),
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=0,
        step=arr.nbytes // max(h, 1),
        data=np.frombuffer(arr.tobytes(), dtype=np.uint8),
    )


def camera_info_msg(frame: CameraFrame) -> object:
    """A distortion-free sensor_msgs/CameraInfo of the frame's pinhole intrinsics."""
    K = frame.intrinsics.matrix()
    P = np.hstack([K, np.zeros((3, 1))])
    return T["sensor_msgs/msg/CameraInfo"](
        header=header(frame.t, frame.frame),
        height=frame.intrinsics.height,
        width=frame.intrinsics.width,
        distortion_model="plumb_bob",
        d=np.zeros(5),
        k=K.reshape(-1),
        r=np.eye(3).reshape(-1),
        p=P.reshape(-1),
        binning_x=0,
        binning_y=0,
        roi=T["sensor_msgs/msg/RegionOfInterest"](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
        ),
    )


def encode_frame(frame: CameraFrame) -> list[Encoded]:
    """Image rgb8 + ``/camera_info``; ``/depth`` (32FC1 metres, inf kept: lossless) and ``/labels`` (mono8
    SemanticClass) when the frame carries them (simulation)."""
    out: list[Encoded] = [
        ("", "sensor_msgs/msg/Image", image_msg(frame.t, frame.frame, frame.rgb, "rgb8")),
        ("/camera_info", "sensor_msgs/msg/CameraInfo", camera_info_msg(frame)),
    ]
    if frame.depth is not None:
        depth = np.asarray(frame.depth, dtype="<f4")
        out.append(("/depth", "sensor_msgs/msg/Image", image_msg(frame.t, frame.frame, depth, "32FC1")))
    if frame.labels is not None:
        labels = np.asarray(frame.labels, dtype=np.uint8)
        out.append(("/labels", "sensor_msgs/msg/Image", image_msg(frame.t, frame.frame, labels, "mono8")))
    return out


def encode_depth(depth: DepthImage) -> list[Encoded]:
    """Image 32FC1 metres (NaN = no depth)."""
    d = np.asarray(depth.depth, dtype="<f4")
    return [("", "sensor_msgs/msg/Image", image_msg(depth.t, depth.frame, d, "32FC1"))]


def _cov9(c: np.ndarray | None, present: bool) -> np.ndarray:
    """ROS covariance: -1 in the first element marks "not provided"."""
    if not present:
        out = np.zeros(9)
        out[0] = -1.0
        return out
    return np.zeros(9) if c is None else np.asarray(c, dtype=float).reshape(9)


def encode_imu(m: ImuMeasurement) -> list[Encoded]:
    """sensor_msgs/Imu; a missing quantity is zero with covariance[0] = -1 (REP 145)."""
    zero3 = np.zeros(3)
    msg = T["sensor_msgs/msg/Imu"](
        header=header(m.t, m.frame),
        orientation=quaternion(m.orientation if m.orientation is not None else (0.0, 0.0, 0.0, 1.0)),
        orientation_covariance=_cov9(m.orientation_cov, m.orientation is not None),
        angular_velocity=vector3(m.angular_velocity if m.angular_velocity is not None else zero3),
        angular_velocity_covariance=_cov9(m.angular_velocity_cov, m.angular_velocity is not None),
        linear_acceleration=vector3(m.linear_acceleration if m.linear_acceleration is not None else zero3),
        linear_acceleration_covariance=_cov9(m.linear_acceleration_cov, m.linear_acceleration is not None),
    )
    return [("", "sensor_msgs/msg/Imu", msg)]


def _cov36(c: np.ndarray | None) -> np.ndarray:
    return np.zeros(36) if c is None else np.asarray(c, dtype=float).reshape(36)


def _odometry(
    t: float, frame: str, child: str, pose: Pose3D, twist: np.ndarray, *, pcov=None, tcov=None
) -> object:
    return T["nav_msgs/msg/Odometry"](
        header=header(t, frame),
        child_frame_id=child,
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose_msg(pose), covariance=_cov36(pcov)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=vector3(twist[:3]), angular=vector3(twist[3:])),
            covariance=_cov36(tcov),
        ),
    )


def encode_odometry(m: OdometryMeasurement | RobotState) -> list[Encoded]:
    """nav_msgs/Odometry of a measurement, or of a :class:`RobotState` (pose in its frame, twist v / omega
    in base_link)."""
    if isinstance(m, RobotState):
        twist = np.array([m.v, 0.0, 0.0, 0.0, 0.0, m.omega])
        msg = _odometry(m.t, m.frame, "base_link", m.pose, twist)
    else:
        twist = np.zeros(6) if m.twist is None else np.asarray(m.twist, dtype=float)
        msg = _odometry(
            m.t, m.frame, m.child_frame, m.pose or Pose3D(), twist, pcov=m.pose_cov, tcov=m.twist_cov
        )
    return [("", "nav_msgs/msg/Odometry", msg)]


def encode_gnss(m: GnssFix) -> list[Encoded]:
    """sensor_msgs/NavSatFix (covariance type KNOWN = 3 when given, else UNKNOWN = 0; service GPS)."""
    msg = T["sensor_msgs/msg/NavSatFix"](
        header=header(m.t, m.frame),
        status=T["sensor_msgs/msg/NavSatStatus"](status=int(m.status), service=1),
        latitude=float(m.latitude),
        longitude=float(m.longitude),
        altitude=float(m.altitude),
        position_covariance=np.zeros(9) if m.cov is None else np.asarray(m.cov, dtype=float).reshape(9),
        position_covariance_type=0 if m.cov is None else 3,
    )
    return [("", "sensor_msgs/msg/NavSatFix", msg)]


def transform_msg(tf: StampedTransform) -> object:
    return T["geometry_msgs/msg/TransformStamped"](
        header=header(tf.t, tf.parent),
        child_frame_id=tf.child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=vector3(tf.translation), rotation=quaternion(tf.rotation)
        ),
    )


def state_transform(state: RobotState, child: str = "base_link") -> StampedTransform:
    """The ``frame -> base_link`` transform of a robot state."""
    q = matrix_to_quat(state.pose.rotation())
    p = state.pose
    return StampedTransform(state.t, state.frame, child, np.array([p.x, p.y, p.z]), q)


def encode_tf(value: TransformBatch | Sequence[StampedTransform] | RobotState) -> list[Encoded]:
    """tf2_msgs/TFMessage of a batch, a list of transforms or a robot state (its base_link transform)."""
    if isinstance(value, RobotState):
        items: Sequence[StampedTransform] = [state_transform(value)]
    elif isinstance(value, TransformBatch):
        items = value.transforms
    else:
        items = value
    msg = T["tf2_msgs/msg/TFMessage"](transforms=[transform_msg(x) for x in items])
    return [("", "tf2_msgs/msg/TFMessage", msg)]
