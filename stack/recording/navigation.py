"""The stack's outputs -> ROS 2 messages: costmaps (nav_msgs/OccupancyGrid in Nav2's mapping, plus the raw
uint8 costs), plans (nav_msgs/Path), the command (geometry_msgs/Twist), the goal (PoseStamped) and the
stage status (diagnostic_msgs/DiagnosticArray)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from stack.core import Costmap, Pose2D, VelocityCommand
from stack.recording.schemas import T, header, point, vector3, yaw_quaternion
from stack.recording.sensors import Encoded, image_msg


def nav2_occupancy_table() -> np.ndarray:
    """(256,) int8: Nav2's costmap -> OccupancyGrid translation (what ``costmap_2d``'s publisher sends):
    0 -> 0, 253 (inscribed) -> 99, 254 (lethal) -> 100, 255 (unknown) -> -1, and 1..252 scaled into 1..98
    as ``1 + (97 * (c - 1)) // 251`` (integer division)."""
    c = np.arange(256, dtype=np.int64)
    table = 1 + (97 * (c - 1)) // 251
    table[0], table[253], table[254], table[255] = 0, 99, 100, -1
    return table.astype(np.int8)


NAV2_OCCUPANCY = nav2_occupancy_table()
#: Suffix of the lossless twin of every costmap topic (sensor_msgs/Image mono8, same stamp and frame;
#: pixel row i = grid row i = y index, column j = x index, the values 0..255 as the stack holds them).
RAW_COSTS_SUFFIX = "/raw_costs"


def encode_costmap(cm: Costmap) -> list[Encoded]:
    """OccupancyGrid (Nav2's values; its origin = the grid's lower-left corner) and the raw costs."""
    data = np.ascontiguousarray(cm.data, dtype=np.uint8)
    ny, nx = data.shape
    origin = T["geometry_msgs/msg/Pose"](
        position=point((cm.origin[0], cm.origin[1], 0.0)), orientation=yaw_quaternion(0.0)
    )
    grid = T["nav_msgs/msg/OccupancyGrid"](
        header=header(cm.t, cm.frame),
        info=T["nav_msgs/msg/MapMetaData"](
            map_load_time=header(cm.t, cm.frame).stamp,
            resolution=float(cm.resolution),
            width=nx,
            height=ny,
            origin=origin,
        ),
        data=NAV2_OCCUPANCY[data].reshape(-1),
    )
    return [
        ("", "nav_msgs/msg/OccupancyGrid", grid),
        (RAW_COSTS_SUFFIX, "sensor_msgs/msg/Image", image_msg(cm.t, cm.frame, data, "mono8")),
    ]


def _headings(xy: np.ndarray) -> np.ndarray:
    """Yaw of each point of a polyline: towards the next point (the last keeps the previous heading)."""
    if len(xy) < 2:
        return np.zeros(len(xy))
    d = np.diff(xy, axis=0)
    yaw = np.arctan2(d[:, 1], d[:, 0])
    return np.append(yaw, yaw[-1])


def path_msg(t: float, frame: str, poses: np.ndarray | None) -> object:
    """nav_msgs/Path of (N, 2) x, y (headings along the path) or (N, 3) x, y, yaw; None or no points ->
    empty path."""
    empty = poses is None or len(poses) == 0
    arr = np.zeros((0, 3)) if empty else np.asarray(poses, dtype=float).reshape(len(poses), -1)
    yaw = arr[:, 2] if arr.shape[1] >= 3 else _headings(arr[:, :2])
    PS = T["geometry_msgs/msg/PoseStamped"]
    items = [
        PS(
            header=header(t, frame),
            pose=T["geometry_msgs/msg/Pose"](position=point((x, y, 0.0)), orientation=yaw_quaternion(a)),
        )
        for (x, y), a in zip(arr[:, :2], yaw, strict=True)
    ]
    return T["nav_msgs/msg/Path"](header=header(t, frame), poses=items)


def encode_path(value: object, frame: str = "odom") -> list[Encoded]:
    """A global plan (``GlobalPlan`` / ``GlobalPlanSnapshot``: ``path`` (N, 2)) or a local plan
    (``LocalPlanSnapshot``: ``plan.trajectory`` (M, 3)) -> nav_msgs/Path. ``frame``: used when the value does
    not name one (the runtime's plan snapshots are in odom)."""
    if hasattr(value, "plan"):  # LocalPlanSnapshot
        poses = value.plan.trajectory
    else:
        poses = value.path
    frame = str(getattr(value, "frame", frame))
    return [("", "nav_msgs/msg/Path", path_msg(float(value.t), frame, poses))]


def encode_command(cmd: VelocityCommand) -> list[Encoded]:
    """geometry_msgs/Twist: linear.x = v (m/s), angular.z = omega (rad/s), as a skid-steer base reads it."""
    msg = T["geometry_msgs/msg/Twist"](
        linear=vector3((cmd.v, 0.0, 0.0)), angular=vector3((0.0, 0.0, cmd.omega))
    )
    return [("", "geometry_msgs/msg/Twist", msg)]


def encode_goal(goal: object, t: float | None = None, frame: str = "odom") -> list[Encoded]:
    """geometry_msgs/PoseStamped of a goal (``GoalStatus`` or anything with ``x``, ``y``, optional
    ``yaw`` / ``frame`` / ``t_start``, e.g. a :class:`Pose2D`)."""
    stamp = t if t is not None else float(getattr(goal, "t_start", 0.0))
    yaw = float(goal.yaw) if isinstance(goal, Pose2D) else float(getattr(goal, "yaw", 0.0) or 0.0)
    msg = T["geometry_msgs/msg/PoseStamped"](
        header=header(stamp, str(getattr(goal, "frame", frame))),
        pose=T["geometry_msgs/msg/Pose"](
            position=point((goal.x, goal.y, 0.0)), orientation=yaw_quaternion(yaw)
        ),
    )
    return [("", "geometry_msgs/msg/PoseStamped", msg)]


#: diagnostic_msgs/DiagnosticStatus levels per stage state; any other state (a new watchdog state) is WARN.
DIAGNOSTIC_LEVELS = {"running": 0, "starting": 3, "stopped": 3, "failed": 2}
_WARN = 1


def _plain(value: object) -> str:
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def encode_stage_status(health: object, t: float | None = None) -> list[Encoded]:
    """DiagnosticArray with one status per stage of a ``HealthSnapshot`` (``t`` and ``stages``: name ->
    health with ``state``, ``last_error`` ...) or of a plain ``{name: health}`` mapping. Every field of a
    stage's health goes into its ``values`` as text, so states and fields added later still show."""
    stages: Mapping[str, object] = health if isinstance(health, Mapping) else health.stages
    stamp = t if t is not None else float(getattr(health, "t", 0.0))
    KV, DS = T["diagnostic_msgs/msg/KeyValue"], T["diagnostic_msgs/msg/DiagnosticStatus"]
    status = []
    for name, h in sorted(stages.items()):
        fields = dataclasses.asdict(h) if dataclasses.is_dataclass(h) else dict(vars(h))
        state = str(fields.get("state", ""))
        status.append(
            DS(
                level=DIAGNOSTIC_LEVELS.get(state, _WARN),
                name=name,
                message=str(fields.get("last_error") or state),
                hardware_id="offroad-nav",
                values=[KV(key=k, value=_plain(v)) for k, v in fields.items()],
            )
        )
    msg = T["diagnostic_msgs/msg/DiagnosticArray"](header=header(stamp, ""), status=status)
    return [("", "diagnostic_msgs/msg/DiagnosticArray", msg)]
