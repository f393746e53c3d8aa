"""The perception stage drops a LiDAR scan without one finite point (a blind sensor), so the cloud goes
stale and the gate stops the robot, instead of publishing an empty cloud that reads as a clear scene."""

from __future__ import annotations

import numpy as np

from stack.config import StackConfig
from stack.core import LidarScan, Pose3D, RobotState
from stack.runtime.mailbox import Sample
from stack.runtime.stage import Inputs
from stack.runtime.stages.perception import PerceptionStage


def _step(stage: PerceptionStage, points: np.ndarray):
    scan = LidarScan(1.0, "lidar", points.astype(np.float32), None, Pose3D(z=1.0))
    samples = {
        "scan": Sample(scan, 1.0, 1),
        "frame": None,
        "state": Sample(RobotState(1.0, Pose3D()), 1.0, 1),
    }
    return stage.step(Inputs(samples, 1.0, frozenset({"scan"})), 1.0)


def test_an_all_nan_scan_is_dropped_and_counted():
    stage = PerceptionStage(StackConfig())
    stage.setup()
    assert _step(stage, np.full((500, 3), np.nan)) is None
    assert stage.info()["dropped_scans"] == 1
    pts = np.full((500, 3), np.nan)
    pts[:10] = [5.0, 0.0, -1.0]  # a few finite returns still make a cloud
    out = _step(stage, pts)
    assert out is not None and len(out["cloud"].points) > 0
    assert stage.info()["dropped_scans"] == 1
