"""Perception stage: LiDAR scan or camera frame -> metric point cloud in odom, switchable live.

Both paths stay constructed; ``perception.mode`` picks which one runs on the next tick, so a switch takes
effect within one perception cycle. Switching to mono resets its scale/shift smoothing (the EMA must not
carry a fit from minutes ago).
"""

from __future__ import annotations

import logging
from typing import Any, Literal

from stack.config import StackConfig
from stack.runtime.stage import Inputs, Stage

log = logging.getLogger(__name__)

DepthModelName = Literal["simulated", "depth-anything-v2"]


def make_depth_model(name: DepthModelName, *, seed: int = 0) -> Any:
    """The monocular depth network (or its simulated stand-in) by name."""
    if name == "simulated":
        from stack.perception.mono.standin import SimulatedDepthConfig, SimulatedDepthModel

        return SimulatedDepthModel(SimulatedDepthConfig(seed=seed))
    from stack import perception

    return perception.DepthAnythingV2()


class PerceptionStage(Stage):
    """Publishes ``cloud`` (``PointCloud``, odom) from ``scan`` (LiDAR mode) or ``frame`` (mono mode)."""

    name = "perception"
    inputs = ("scan", "frame", "state")
    outputs = ("cloud",)

    def __init__(
        self,
        config: StackConfig,
        *,
        depth_model: Any = None,
        depth_model_name: DepthModelName = "simulated",
        seed: int = 0,
    ):
        super().__init__(config)
        self._depth_model = depth_model
        self.depth_model_name = depth_model_name if depth_model is None else type(depth_model).__name__
        self.seed = seed
        self.lidar = None
        self.mono = None
        self._mode = config.perception.mode
        self.switches = 0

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

        self.lidar = LidarPerception(self.config.perception.lidar)
        self.mono = None  # built on first use: the depth network is heavy

    def _mono(self):
        if self.mono is None:
            from stack.perception import MonoPerception

            if self._depth_model is None:
                self._depth_model = make_depth_model(self.depth_model_name, seed=self.seed)
            self.mono = MonoPerception(self.config.perception.mono, self._depth_model)
        return self.mono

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

            self.lidar = LidarPerception(new.perception.lidar)
        if new.perception.mono != old.perception.mono and self.mono is not None:
            if hasattr(self.mono, "set_config"):
                self.mono.set_config(new.perception.mono)
            else:
                self.mono = None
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
            cloud = self.lidar.process(scan, scan.sensor_pose.matrix(), robot_pose=state.pose)
        else:
            frame = inputs["frame"]
            if frame is None or frame.sensor_pose is None:
                return None
            from stack.perception.mono.sparse import stcd_points

            sparse = stcd_points(frame) if frame.depth is not None else None
            cloud = self._mono().process(frame, sparse, frame.sensor_pose.matrix())
        return {"cloud": cloud}

    def info(self) -> dict[str, Any]:
        return {"mode": self._mode, "depth_model": self.depth_model_name, "switches": self.switches}
