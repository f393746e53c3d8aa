"""Lazy mono clouds: the same points as an eager cloud, computed once, only when read."""

from __future__ import annotations

import numpy as np

from stack.config import StackConfig, apply_params
from stack.core import CameraFrame, CameraIntrinsics
from stack.core.transforms import Pose3D
from stack.runtime.lazy_cloud import LazyPointCloud
from stack.runtime.stages.perception import PerceptionStage


def test_lazy_cloud_computes_once_and_only_when_read():
    calls = []

    def make():
        calls.append(1)
        return np.ones((4, 3), np.float32), np.arange(4)

    cloud = LazyPointCloud(1.0, "odom", "mono", {"k": 1}, make)
    assert cloud.t == 1.0 and cloud.source == "mono" and cloud.info == {"k": 1}
    assert not cloud.materialized and calls == []
    assert cloud.points.shape == (4, 3)
    assert list(cloud.labels) == [0, 1, 2, 3]
    assert len(calls) == 1 and cloud.materialized


def _frames(n: int) -> list[CameraFrame]:
    k = CameraIntrinsics()
    rng = np.random.default_rng(3)
    v = np.arange(k.height, dtype=np.float64)[:, None] - k.cy + 0.5
    depth = np.where(v > 0, 0.76 * k.fy / np.where(v > 0, v, 1.0), np.inf)
    depth = np.broadcast_to(np.minimum(depth, 30.0), (k.height, k.width)).astype(np.float32)
    pose = Pose3D(0.85, 0.0, 0.76, -np.pi / 2, 0.0, -np.pi / 2)
    out = []
    for i in range(n):
        rgb = rng.integers(0, 255, (k.height, k.width, 3), dtype=np.uint8)
        labels = np.ones((k.height, k.width), np.uint8)
        out.append(CameraFrame(0.1 * i, "camera_optical", rgb, k, depth.copy(), labels, pose))
    return out


def test_lazy_and_eager_mono_clouds_are_identical():
    cfg = apply_params(StackConfig(), {"perception.mode": "mono"})
    clouds = {}
    for lazy in (False, True):
        stage = PerceptionStage(cfg, seed=5)
        stage.setup()
        stage.lazy_clouds = lazy
        mono = stage._mono()
        clouds[lazy] = [stage._mono_cloud(mono, f, f.sensor_pose.matrix()) for f in _frames(3)]
    eager, lazy = clouds[False], clouds[True]
    assert isinstance(lazy[-1], LazyPointCloud) and not lazy[-1].materialized
    assert any(len(c.points) for c in eager)
    for a, b in zip(eager, lazy, strict=True):
        np.testing.assert_array_equal(a.points, b.points)
        np.testing.assert_array_equal(a.labels, b.labels)
        assert a.info.get("n_out") == b.info.get("n_out")
        assert a.info.get("scale") == b.info.get("scale")
