"""A recorded drive as the pipeline's source: the same ``state``, ``scan`` and ``frame`` topics as the
simulator, plus the ``imu``, ``odom`` and ``gnss`` measurements, read through :class:`stack.replay.Playback`.

The loop is open: nothing reads ``cmd``; commands are computed, shown and recorded, never applied.

Time: runner time ``t`` plays recording time ``s0 + (t - t0) * rate`` (``s0`` the first stamp, ``t0`` the
runner time playback started; ``rate`` 0 plays 1:1). Every message whose stamp is due is published on the
tick that reaches it, stamped with its own runner time (snapped to the tick when within a nanosecond, the
precision of a ROS stamp, so a simulator recording replays onto the very ticks it was recorded at). A topic
keeps its newest value per tick. In the stepped runner the clock follows the stamps, so a replay is
deterministic and runs as fast as the stages allow.

Scans and frames get ``sensor_pose`` (the sensor in ``odom`` at their stamp) from the recording's tf tree
when it connects ``odom`` to the sensor frame, else from the robot state and the robot file's extrinsic
(or the recording's ``tf_static`` base -> sensor edge when present). A scan or frame without a pose is
reported as ``missing_transform`` and skipped; every issue Playback reports is counted in :meth:`info`.
"""

from __future__ import annotations

import logging
from dataclasses import replace
from typing import Any

import numpy as np

from stack.config import StackConfig
from stack.core import (
    CameraFrame,
    Pose3D,
    RobotState,
    SparseDepthPoints,
)
from stack.core.robot_file import RobotFile
from stack.localization.measurements import GnssFix, ImuMeasurement, OdometryMeasurement
from stack.replay import (
    DecodedCloud,
    DepthImage,
    Playback,
    PlaybackConfig,
    RecordingError,
    TransformBatch,
    TransformError,
)
from stack.runtime.stage import Inputs, ResetStage, Stage
from stack.runtime.stages.robot_poses import (
    MapPointsUnavailable,
    NoSensorPose,
    fallback_intrinsics,
    map_points_in_frame,
    sensor_pose,
    state_from_tf,
)

log = logging.getLogger(__name__)

#: How close (s) a message's runner time must be to the tick to be stamped with the tick's time.
SNAP_S = 1e-6
TF_TOPICS = ("/tf", "/tf_static")


class ReplaySource(Stage):
    """Publishes ``truth_state`` (the recorded pose; the localization stage makes ``state`` of it), ``scan``,
    ``frame``, ``imu``, ``odom`` and ``gnss`` from a recording (see the module docstring); ``info()`` carries
    playback progress and the report's issue counts."""

    name = "source"
    inputs = ()
    outputs = ("truth_state", "scan", "frame", "imu", "odom", "gnss")

    def __init__(
        self,
        config: StackConfig,
        robot: RobotFile,
        *,
        path: str | None = None,
        playback: PlaybackConfig | None = None,
    ):
        super().__init__(config)
        self.robot = robot
        self._extrinsics = robot.extrinsics()  # base_link -> sensor mounts of the (frozen) robot file
        self.path = path or config.source.path
        if not self.path:
            raise ValueError("ReplaySource needs a recording (source.path)")
        self.playback_config = playback or PlaybackConfig()
        self.playback: Playback | None = None
        self._iter = None
        self._next = None
        self._s0: float | None = None
        self._t0 = 0.0
        self._state: RobotState | None = None
        self._state_stamp: float | None = None
        self.laps = 0
        self.ended = False
        self.published: dict[str, int] = {}
        self.skipped: dict[str, int] = {}
        self._totals: dict[str, Any] = {"read": 0, "yielded": 0, "issues": {}}
        self.last_stamp: float | None = None
        self._frames: list[tuple[float, CameraFrame]] = []  # this step's frames, before their companions
        self._companions: dict[tuple[str, float], np.ndarray] = {}  # (depth | labels, stamp) -> image
        self._map_points: tuple[float, str, np.ndarray] | None = None  # newest SLAM points: stamp, frame, xyz

    # -- lifecycle --------------------------------------------------------------------------------
    def rate_hz(self) -> float:
        return self.config.runner.physics_hz

    def _rate(self) -> float:
        return self.config.source.rate or 1.0

    def _topics(self) -> list[str]:
        return [*self.robot.topics(), *TF_TOPICS]

    def _open(self) -> None:
        if self.playback is not None:
            self._fold_report()
        self.playback = Playback(self.path, topics=self._topics(), config=self.playback_config)
        self._iter = iter(self.playback)
        self._next = next(self._iter, None)
        if self._next is not None and self._s0 is None:
            self._s0 = self._next.stamp
        self._t0 = self.now if self.laps == 0 else self._t0 + self._lap_s
        self.ended = self._next is None

    def setup(self) -> None:
        self.laps = 0
        self._s0 = None
        self.playback = None
        self._state = self._state_stamp = None
        self.ended = False
        self._open()

    def reset(self) -> None:
        """A restart after a failure goes on where playback was (only a ResetStage rewinds)."""
        if self.playback is None:
            self.setup()

    def on_reset(self, command: ResetStage) -> None:
        self.setup()

    # -- time -------------------------------------------------------------------------------------
    @property
    def _lap_s(self) -> float:
        """Runner seconds one pass of the recording takes (to its last stamp, plus one tick)."""
        end = self.last_stamp if self.last_stamp is not None else self._s0 or 0.0
        return (end - (self._s0 or 0.0)) / self._rate() + 1.0 / self.rate_hz()

    def runner_time(self, stamp: float) -> float:
        """The runner time at which recording time ``stamp`` plays (this lap)."""
        return self._t0 + (stamp - (self._s0 or 0.0)) / self._rate()

    # -- work -------------------------------------------------------------------------------------
    def step(self, inputs: Inputs, t: float) -> dict[str, Any] | None:
        out: dict[str, Any] = {}
        while True:
            if self._next is None:
                if not self.ended:
                    self.ended = True
                    log.info(
                        "replay: end of %s at recording t=%s (lap %d)", self.path, self.last_stamp, self.laps
                    )
                if not self.config.source.loop or self.last_stamp is None:
                    break
                self.laps += 1
                self._open()
                continue
            msg = self._next
            rt = self.runner_time(msg.stamp)
            if rt > t + SNAP_S:
                break
            self._next = next(self._iter, None)
            self.last_stamp = max(msg.stamp, self.last_stamp if self.last_stamp is not None else msg.stamp)
            rt = t if abs(rt - t) <= SNAP_S else rt
            self._handle(msg, rt, out)
        self._attach_companions(out)
        for k in out:
            self.published[k] = self.published.get(k, 0) + 1
        return out or None

    def _skip(self, why: str) -> None:
        self.skipped[why] = self.skipped.get(why, 0) + 1

    def _handle(self, msg: Any, rt: float, out: dict[str, Any]) -> None:
        item, topic, r = msg.item, msg.topic, self.robot
        if isinstance(item, OdometryMeasurement):
            if topic == r.state_topic and item.pose is not None:
                tw = np.zeros(6) if item.twist is None else np.asarray(item.twist, dtype=float)
                self._state = RobotState(rt, item.pose, float(tw[0]), float(tw[5]), r.odom_frame)
                self._state_stamp = msg.stamp
                out["truth_state"] = self._state
            if r.odometry is not None and topic == r.odometry.topic:
                out["odom"] = replace(item, t=rt)
        elif isinstance(item, ImuMeasurement):
            out["imu"] = replace(item, t=rt)
        elif isinstance(item, GnssFix):
            out["gnss"] = replace(item, t=rt)
        elif isinstance(item, TransformBatch):
            if r.state_topic is None and not item.static:
                self._state_from_tf(item, rt, out)
        elif isinstance(item, DecodedCloud):
            if r.lidar is not None and topic == r.lidar.topic:
                pose = self._sensor_pose(item.scan.frame, msg.stamp, topic)
                if pose is not None:
                    out["scan"] = replace(item.scan, t=rt, sensor_pose=pose)
            if r.camera is not None and topic == r.camera.map_points_topic:
                self._map_points = (msg.stamp, item.scan.frame, np.asarray(item.scan.points, np.float64))
        elif isinstance(item, CameraFrame) and r.camera is not None:
            if topic == r.camera.topic:
                pose = self._sensor_pose(item.frame, msg.stamp, topic)
                if pose is not None:
                    frame = replace(self._calibrated(item, topic), t=rt, sensor_pose=pose)
                    self._frames.append((msg.stamp, frame))
            elif topic == r.camera.labels_topic:
                self._companions[("labels", msg.stamp)] = np.ascontiguousarray(item.rgb[:, :, 0])
        elif isinstance(item, DepthImage) and r.camera is not None and topic == r.camera.depth_topic:
            # no depth on the wire (NaN here) is the frame's sky / no return: inf, as the simulator holds it
            self._companions[("depth", msg.stamp)] = np.where(np.isnan(item.depth), np.inf, item.depth)

    def _attach_companions(self, out: dict[str, Any]) -> None:
        """Publish the newest frame of this step with the depth and labels images of its stamp (a recorder
        writes them together, so they are due on the same tick)."""
        if self._frames:
            stamp, frame = self._frames[-1]
            depth = self._companions.get(("depth", stamp))
            labels = self._companions.get(("labels", stamp))
            out["frame"] = replace(
                frame,
                depth=depth if depth is not None else frame.depth,
                labels=labels if labels is not None else frame.labels,
                sparse=self._sparse_for(frame, stamp),
            )
        self._frames.clear()
        self._companions.clear()

    def _sparse_for(self, frame: CameraFrame, stamp: float) -> SparseDepthPoints | None:
        """The newest SLAM map points projected into ``frame`` (recorded at ``stamp``; see
        :func:`map_points_in_frame`); unusable ones are skipped and reported."""
        try:
            return map_points_in_frame(
                self.playback.tf,
                self.robot,
                frame,
                self._map_points,
                stamp=stamp,
                max_depth=self.config.perception.mono.max_depth,
            )
        except MapPointsUnavailable as e:
            if e.kind == "stale":
                self._skip("stale_map_points")
            else:
                self.playback.issue("missing_transform", self.robot.camera.map_points_topic, stamp, e.reason)
                self._skip("no_map_points_pose")
            return None

    def _state_from_tf(self, batch: TransformBatch, rt: float, out: dict[str, Any]) -> None:
        r = self.robot
        if not any(tf.child == r.base_frame for tf in batch.transforms):
            return
        try:
            self._state = state_from_tf(
                self.playback.tf, r, batch.t, rt=rt, prev=self._state, prev_stamp=self._state_stamp
            )
        except TransformError as e:
            self.playback.issue("missing_transform", "/tf", batch.t, e.reason)
            return
        self._state_stamp = batch.t
        out["truth_state"] = self._state

    def _calibrated(self, frame: CameraFrame, topic: str) -> CameraFrame:
        """The frame with its camera's calibration: the CameraInfo's (an image read just before its first
        CameraInfo is rectified with it now), else the robot file's fallback intrinsics, else as decoded."""
        model = self.playback.cameras.get(frame.frame)
        if model is not None:
            if frame.intrinsics == model.rectified_intrinsics():
                return frame
            if not self.playback_config.undistort:
                return replace(frame, intrinsics=model.intrinsics())
            try:
                return self.playback.undistorter.undistort(frame, model, topic)
            except RecordingError as e:
                self.playback.issue(e.kind, topic, e.stamp, e.reason)
                return frame
        return fallback_intrinsics(frame, self.robot)

    def _sensor_pose(self, frame: str, stamp: float, topic: str) -> Pose3D | None:
        """The sensor in odom at ``stamp``: the recorded tree, else state x extrinsic; None (reported)."""
        try:
            return sensor_pose(
                self.playback.tf,
                self.robot,
                frame,
                stamp,
                state=self._state,
                extrinsics=self._extrinsics,
                tree_name="the recording's tf",
            )
        except NoSensorPose as e:
            self.playback.issue("missing_transform", topic, stamp, e.reason)
            self._skip("no_pose")
            return None

    # -- status -----------------------------------------------------------------------------------
    @staticmethod
    def _add_issues(rep: Any, issues: dict[str, int]) -> dict[str, int]:
        """``issues`` (``kind:topic`` -> count) with the counts of playback report ``rep`` added."""
        for (kind, topic), n in rep.counts.items():
            key = f"{kind}:{topic or '<file>'}"
            issues[key] = issues.get(key, 0) + n
        return issues

    def _fold_report(self) -> None:
        rep = self.playback.report
        self._totals["read"] += rep.read
        self._totals["yielded"] += rep.yielded
        self._add_issues(rep, self._totals["issues"])

    def report(self) -> dict[str, Any]:
        """Playback totals over every lap so far: read, yielded, issues ``kind:topic`` -> count, the last
        issue's text and whether the file was truncated."""
        rep = self.playback.report if self.playback is not None else None
        issues = dict(self._totals["issues"])
        if rep is not None:
            self._add_issues(rep, issues)
        return {
            "read": self._totals["read"] + (rep.read if rep else 0),
            "yielded": self._totals["yielded"] + (rep.yielded if rep else 0),
            "issues": issues,
            "last_issue": str(rep.issues[-1]) if rep and rep.issues else None,
            "truncated": rep.truncated if rep else None,
        }

    def info(self) -> dict[str, Any]:
        s0 = self._s0 or 0.0
        return {
            "kind": "replay",
            "recording": str(self.path),
            "robot": self.robot.name,
            "rate": self.config.source.rate,
            "loop": self.config.source.loop,
            "laps": self.laps,
            "ended": self.ended,
            "played_s": None if self.last_stamp is None else round(self.last_stamp - s0, 6),
            "published": dict(self.published),
            "skipped": dict(self.skipped),
            "report": self.report(),
        }


def replay_config(
    config: StackConfig,
    path: str,
    *,
    rate: float = 1.0,
    loop: bool = False,
    robot: str | None = None,
) -> StackConfig:
    """``config`` with ``source.kind = replay`` on ``path`` and the robot file's body as ``config.robot``
    (see :func:`robot_source_config`). Raises :class:`stack.core.robot_file.RobotFileError` or pydantic's
    ``ValidationError``."""
    from stack.core.source_config import SourceConfig

    return robot_source_config(
        config, SourceConfig(kind="replay", path=str(path), rate=rate, loop=loop, robot=robot)
    )


def robot_source_config(config: StackConfig, source: Any) -> StackConfig:
    """``config`` on ``source`` (a recording or a live robot) with its robot file's body (the simulator's
    robot by default) as ``config.robot``; planner limits above the robot's are lowered to its limits
    (logged), as the robot's platform would clamp them; a live robot's (``ros2``) robot-state and sensor
    timeouts lower ``safety.state_timeout_s`` and ``safety.perception_timeout_s`` to them. Raises
    :class:`stack.core.robot_file.RobotFileError` or pydantic's ``ValidationError``."""
    from stack.config import planner_limits
    from stack.core.robot_file import SIM_ROBOT_FILE, load_robot_file

    robot_file = load_robot_file(source.robot or SIM_ROBOT_FILE)
    data = config.model_dump()
    data["robot"], data["source"] = robot_file.robot.model_dump(), source.model_dump()
    for lim in planner_limits(config.model_copy(update={"robot": robot_file.robot})):
        if lim.exceeded:
            log.info(
                "%s: %s.%s %s -> %s (the robot's %s)",
                source.kind,
                lim.section,
                lim.key,
                lim.value,
                lim.clamped,
                lim.robot_field,
            )
            section = data
            for part in lim.section.split("."):
                section = section[part]
            section[lim.key] = lim.clamped
    if source.kind == "ros2":  # a live robot's own staleness limits
        t = robot_file.timeouts
        sensors = [s for s, part in ((t.lidar_s, robot_file.lidar), (t.camera_s, robot_file.camera)) if part]
        limits = {"state_timeout_s": t.state_s}
        if sensors:  # the perception input is stale once the slower of the robot's 3D sensors is
            limits["perception_timeout_s"] = max(sensors)
        for key, value in limits.items():
            if data["safety"][key] > value:
                log.info("ros2: safety.%s %s -> %s (the robot file's)", key, data["safety"][key], value)
                data["safety"][key] = value
    return StackConfig.model_validate(data)


def keep_source(config: StackConfig, source: Any) -> StackConfig:
    """``config`` (a new preset, a restored state) on the run's ``source``: a replay or a live robot keeps
    its recording / robot file and the file's body (planner limits lowered to it, as
    :func:`robot_source_config` does)."""
    if source.kind in ("replay", "ros2"):
        return robot_source_config(config, source)
    return config.model_copy(update={"source": source})
