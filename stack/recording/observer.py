"""Record a running stack: a runner observer that writes what the stages publish into an MCAP file.

Bus topic -> recorded topic (ROS 2 types, see :func:`stack.recording.default_topics`):

==============  ==========================================================================
``scan``        ``/lidar/points`` (PointCloud2, sensor frame)
``frame``       ``/camera/image`` (+ ``/camera_info``, ``/depth``, ``/labels`` when known)
``state``       ``/ground_truth/odom`` (Odometry) and ``/tf`` (odom -> base_link)
``imu``         ``/imu/data``; ``odom``: ``/odom``; ``gnss``: ``/gps/fix``
``map``         ``/costmap/local`` (the inflated local costmap the planners read) and
                ``/costmap/global``, each with its lossless ``/raw_costs``
``global_plan`` ``/plan/global``; ``local_plan``: ``/plan/local`` (the band)
``cmd``         ``/cmd_vel``; ``goal``: ``/goal_pose``; ``health``: ``/diagnostics``
==============  ==========================================================================

``static`` transforms (the sensor mounts) are written on ``/tf_static`` before the first message. Log
times are runner times. A value that fails to encode is logged (once per topic) and counted, never raised:
recording must not stop the robot.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from stack.recording.recorder import Recorder
from stack.replay.types import StampedTransform, TransformBatch
from stack.runtime.observer import RunnerObserver

log = logging.getLogger(__name__)


def _map_topics(snap: Any) -> list[tuple[str, Any]]:
    return [("/costmap/local", snap.local_inflated), ("/costmap/global", snap.global_)]


#: bus topic -> [(recorded topic, value -> value to encode)]
TOPIC_MAP: dict[str, Any] = {
    "scan": lambda v: [("/lidar/points", v)],
    "frame": lambda v: [("/camera/image", v)],
    "truth_state": lambda v: [("/ground_truth/odom", v), ("/tf", v)],
    "imu": lambda v: [("/imu/data", v)],
    "odom": lambda v: [("/odom", v)],
    "gnss": lambda v: [("/gps/fix", v)],
    "map": _map_topics,
    "global_plan": lambda v: [("/plan/global", v)],
    "local_plan": lambda v: [("/plan/local", v)],
    "cmd": lambda v: [("/cmd_vel", v)],
    "goal": lambda v: [("/goal_pose", v)],
    "health": lambda v: [("/diagnostics", v)],
}


def mount_transforms(extrinsics: dict[str, np.ndarray], parent: str = "base_link") -> list[StampedTransform]:
    """Static ``parent -> frame`` transforms of 4x4 base_link <- sensor matrices (for ``/tf_static``)."""
    return [
        StampedTransform(
            0.0, parent, frame, np.asarray(T[:3, 3], float), Rotation.from_matrix(T[:3, :3]).as_quat(), True
        )
        for frame, T in extrinsics.items()
    ]


class RecordingObserver(RunnerObserver):
    """``runner.add_observer(RecordingObserver(path, static=...))``; :meth:`close` finishes the file."""

    def __init__(self, path: str | Path, *, static: Sequence[StampedTransform] = ()) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.recorder = Recorder(self.path)
        self.static = tuple(static)
        self._static_written = False
        self.failures: dict[str, int] = {}

    def on_publish(self, topic: str, value: Any, t: float) -> None:
        route = TOPIC_MAP.get(topic)
        if route is None or value is None or self.recorder.closed:
            return
        if not self._static_written:
            self._static_written = True
            if self.static:
                batch = TransformBatch(max(t, 0.0), self.static, static=True)
                self._write("/tf_static", batch, max(t, 0.0))
        for name, item in route(value):
            if item is not None:
                self._write(name, item, max(t, 0.0))

    def _write(self, name: str, item: Any, t: float) -> None:
        try:
            self.recorder.write(name, item, t)
        except Exception as e:  # noqa: BLE001 - a value that does not encode must not stop the stack
            n = self.failures[name] = self.failures.get(name, 0) + 1
            if n == 1:
                log.warning("recording %s: %s at t=%.3f not written: %r", self.path.name, name, t, e)

    def close(self) -> None:
        """Write the index and footer (idempotent)."""
        self.recorder.close()


def episode_recording(folder: str | Path, spec: Any, runner: Any) -> RecordingObserver:
    """A recorder of one benchmark episode in ``folder`` (``<label>_<world>_<goal>_run<k>.mcap``), with the
    simulator's sensor mounts on ``/tf_static``, observing ``runner``."""
    from stack.core.robot_file import SIM_ROBOT_FILE, load_robot_file

    robot = load_robot_file(SIM_ROBOT_FILE)
    world = Path(str(spec.world)).stem
    name = f"{spec.label}_{world}_{spec.goal}_run{spec.run}.mcap"
    safe = "".join(c if c.isalnum() or c in "-_.=" else "_" for c in name)
    obs = RecordingObserver(
        Path(folder) / safe, static=mount_transforms(robot.extrinsics(), robot.base_frame)
    )
    runner.add_observer(obs)
    return obs
