"""Perception stage: LiDAR scan or camera frame -> metric point cloud in odom, switchable live.

Both paths stay constructed; ``perception.mode`` picks which one runs on the next tick, so a switch takes
effect within one perception cycle. Switching to mono resets its scale/shift smoothing (the EMA must not
carry a fit from minutes ago).
"""

from __future__ import annotations

import logging
from typing import Any, Literal

from stack.config import StackConfig
from stack.core.messages import DepthView
from stack.runtime.stage import Inputs, Stage
from stack.runtime.stages.localization import sensor_on_estimate

log = logging.getLogger(__name__)

DepthModelName = Literal["standin", "depth_anything_v2"]

#: Mono config fields that change the depth network itself (anything else only rebuilds the pipeline).
_MODEL_FIELDS = ("depth_model", "model_path", "input_size")


def depth_model_label(model: Any) -> str:
    """A short name of a depth model for ``/status``."""
    return str(getattr(model, "name", None) or type(model).__name__)


class PerceptionStage(Stage):
    """Publishes ``cloud`` (``PointCloud``, odom) from ``scan`` (LiDAR mode) or ``frame`` (mono mode)."""

    name = "perception"
    inputs = ("scan", "frame", "state", "truth_state")
    outputs = ("cloud",)

    def __init__(self, config: StackConfig, *, depth_model: Any = None, seed: int = 0):
        super().__init__(config)
        self._injected_model = depth_model is not None
        self._depth_model = depth_model
        self.seed = seed
        self._vins = None
        self.lidar = None
        self.mono = None
        self._mode = config.perception.mode
        self.switches = 0
        self.dropped_scans = 0  # LiDAR scans without a single finite point
        #: mono clouds back-project on first read (identical points; unread clouds cost nothing)
        self.lazy_clouds = True

    def rate_hz(self) -> float:
        r = self.config.runner
        return r.perception_lidar_hz if self.config.perception.mode == "lidar" else r.perception_mono_hz

    def latency_s(self) -> float:
        r = self.config.runner
        return (
            r.perception_lidar_latency_s
            if self.config.perception.mode == "lidar"
            else r.perception_mono_latency_s
        )

    def triggers(self) -> tuple[str, ...]:
        return ("scan",) if self.config.perception.mode == "lidar" else ("frame",)

    def setup(self) -> None:
        from stack.perception import LidarPerception

        self.lidar = LidarPerception(self.config.perception.lidar, robot=self.config.robot)
        self.mono = None  # built on first use: the depth network is heavy

    def _mono(self):
        if self.mono is None:
            from stack.perception import MonoPerception

            if self._depth_model is None:
                self._depth_model = self._build_model()
            self.mono = MonoPerception(self.config.perception.mono, self._depth_model)
        return self.mono

    def _build_model(self) -> Any:
        from stack.perception import SimulatedDepthConfig, SimulatedDepthModel, build_depth_model

        cfg = self.config.perception.mono
        if cfg.depth_model == "standin":  # seeded like the simulator, so a run replays identically
            return SimulatedDepthModel(SimulatedDepthConfig(seed=self.seed))
        return build_depth_model(cfg)

    def _sparse(self, frame: Any) -> Any:
        """Sparse metric depth for the fit, from the source the mono config names."""
        from stack.perception import VinsSimConfig, VinsSimulatedSource, stcd_points

        cfg = self.config.perception.mono
        if cfg.sparse_source == "external":
            return frame.sparse  # a SLAM's map points, projected into the frame by its source
        if frame.depth is None:
            return None
        if cfg.sparse_source == "vins_sim":
            if self._vins is None:
                self._vins = VinsSimulatedSource(VinsSimConfig(seed=self.seed))
            return self._vins.points(frame)
        return stcd_points(frame, max_depth=cfg.max_depth)

    def _reset_mono_smoothing(self) -> None:
        if self.mono is None:
            return
        if hasattr(self.mono, "reset"):
            self.mono.reset()
        else:
            self.mono = None

    def configure(self, old: StackConfig, new: StackConfig) -> None:
        if new.perception.lidar != old.perception.lidar and self.lidar is not None:
            from stack.perception import LidarPerception

            self.lidar = LidarPerception(new.perception.lidar, robot=new.robot)
        if new.perception.mono != old.perception.mono:
            if not self._injected_model and any(
                getattr(new.perception.mono, f) != getattr(old.perception.mono, f) for f in _MODEL_FIELDS
            ):
                self._depth_model = None
            self.mono = None  # rebuilt on the next mono frame with the new config
        if new.perception.mode != self._mode:
            log.info("perception: %s -> %s", self._mode, new.perception.mode)
            self._mode = new.perception.mode
            self.switches += 1
            if self._mode == "mono":
                self._reset_mono_smoothing()

    def step(self, inputs: Inputs, t: float) -> dict[str, Any] | None:
        state = inputs["state"]
        if state is None:
            return None
        if self._mode == "lidar":
            scan = inputs["scan"]
            if scan is None or scan.sensor_pose is None:
                return None
            sensor = sensor_on_estimate(scan.sensor_pose, inputs["truth_state"], state)
            cloud = self.lidar.process(scan, sensor.matrix(), robot_pose=state.pose)
            info = cloud.info if isinstance(cloud.info, dict) else {}
            if info.get("n_in", 0) > 0 and info.get("dropped_invalid") == info["n_in"]:
                # not one finite point: a blind sensor, not an empty scene; publishing the empty cloud would
                # keep the input fresh and let the robot drive on, dropping it lets the gate stop on staleness
                self.dropped_scans += 1
                log.log(
                    logging.WARNING if self.dropped_scans == 1 else logging.DEBUG,
                    "perception: scan at t=%.3f has no finite point, dropped (%d so far)",
                    scan.t,
                    self.dropped_scans,
                )
                return None
        else:
            frame = inputs["frame"]
            if frame is None or frame.sensor_pose is None:
                return None
            mono = self._mono()
            T = sensor_on_estimate(frame.sensor_pose, inputs["truth_state"], state).matrix()
            cloud = self._mono_cloud(mono, frame, T)
            depth = mono.last_depth
            if depth is not None:
                # the view lets mapping clear stored obstacles this frame looks through
                cloud = cloud.with_depth_view(DepthView(depth, frame.intrinsics, T, frame.rgb))
        return {"cloud": cloud}

    def _mono_cloud(self, mono: Any, frame: Any, T: Any) -> Any:
        """The frame's cloud: depth, fit and smoothing now (they carry state from frame to frame), the
        back-projection when a consumer first reads the points (see ``stack.runtime.lazy_cloud``)."""
        sparse = self._sparse(frame)
        if not self.lazy_clouds or not hasattr(mono, "depth"):
            return mono.process(frame, sparse, T)
        import numpy as np

        from stack.core import PointCloud
        from stack.perception.mono.backproject import backproject
        from stack.runtime.lazy_cloud import LazyPointCloud

        depth, info = mono.depth(frame, sparse)
        mono.last_depth = depth
        if depth is None:
            return PointCloud(frame.t, "odom", np.zeros((0, 3), np.float32), "mono", None, info)
        cfg = mono.config
        intrinsics, labels = frame.intrinsics, frame.labels

        def make() -> tuple[Any, Any]:
            pts, idx = backproject(depth, intrinsics, T, max_depth=cfg.max_depth, stride=cfg.pixel_stride)
            info["n_out"] = int(len(pts))
            return pts, None if labels is None else np.asarray(labels).reshape(-1)[idx]

        return LazyPointCloud(frame.t, "odom", "mono", info, make)

    def info(self) -> dict[str, Any]:
        model = self.config.perception.mono.depth_model
        if self._depth_model is not None:
            model = depth_model_label(self._depth_model)
        return {
            "mode": self._mode,
            "depth_model": model,
            "switches": self.switches,
            "dropped_scans": self.dropped_scans,
        }
