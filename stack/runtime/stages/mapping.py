"""Mapping stage: point cloud -> CSF ground segmentation -> elevation map -> local and global costmaps."""

from __future__ import annotations

from typing import Any

from stack.config import StackConfig
from stack.runtime.snapshots import MapSnapshot
from stack.runtime.stage import Inputs, ResetStage, Stage


class MappingStage(Stage):
    """Publishes ``map`` (:class:`MapSnapshot`) for each new ``cloud``. ``ground_filter`` replaces CSF
    (tests). Its status carries the latest cloud's ground-filter choice and footprint check
    (``ground_filter``: regime, terrain, check, reason)."""

    name = "mapping"
    inputs = ("cloud", "state")
    outputs = ("map",)

    def __init__(self, config: StackConfig, *, ground_filter: Any = None):
        super().__init__(config)
        self.ground_filter = ground_filter
        self.pipeline = None
        self.last_timings: dict[str, float] = {}
        self.last_map_version: int | None = None
        self.last_csf: dict[str, Any] = {}
        self.last_ground: dict[str, Any] | None = None

    def rate_hz(self) -> float:
        r = self.config.runner
        return r.mapping_lidar_hz if self.config.perception.mode == "lidar" else r.mapping_mono_hz

    def latency_s(self) -> float:
        r = self.config.runner
        return (
            r.mapping_lidar_latency_s if self.config.perception.mode == "lidar" else r.mapping_mono_latency_s
        )

    def triggers(self) -> tuple[str, ...]:
        return ("cloud",)

    def setup(self) -> None:
        from stack.mapping import MappingPipeline

        c = self.config
        self.pipeline = MappingPipeline(
            c.mapping.elevation,
            c.mapping.costmap,
            c.ground.csf,
            ground_filter=self.ground_filter,
            robot=c.robot,
        )

    def configure(self, old: StackConfig, new: StackConfig) -> None:
        if self.pipeline is None:
            return
        changes: dict[str, Any] = {}
        if new.mapping.elevation != old.mapping.elevation:
            changes["elevation"] = new.mapping.elevation
        if new.mapping.costmap != old.mapping.costmap:
            changes["costmap"] = new.mapping.costmap
        if new.ground.csf != old.ground.csf:
            changes["csf"] = new.ground.csf
        if changes:
            self.pipeline.set_config(**changes)

    def on_reset(self, command: ResetStage) -> None:
        if self.pipeline is not None:
            self.pipeline.reset()

    def params(self) -> dict[str, Any]:
        """The values this stage maps with, as dotted keys."""
        out: dict[str, Any] = {}
        for prefix, model in (
            ("ground.csf", self.config.ground.csf),
            ("mapping.elevation", self.config.mapping.elevation),
            ("mapping.costmap", self.config.mapping.costmap),
        ):
            for k, v in model.model_dump().items():
                out[f"{prefix}.{k}"] = v
        return out

    def step(self, inputs: Inputs, t: float) -> dict[str, Any] | None:
        cloud, state = inputs["cloud"], inputs["state"]
        if cloud is None or state is None:
            return None
        output = self.pipeline.update(cloud, state.pose)
        self.last_timings = dict(output.timings)
        check = output.ground_check
        self.last_ground = None if check is None else check.as_dict()
        params = self.params()
        snap = MapSnapshot(t, output, params, self.config_version, cloud.source)
        self.last_map_version = self.config_version
        self.last_csf = {k: v for k, v in params.items() if k.startswith("ground.csf.")}
        return {"map": snap}

    def info(self) -> dict[str, Any]:
        return {
            "timings_ms": {k: round(v, 2) for k, v in self.last_timings.items()},
            "map_config_version": self.last_map_version,
            "map_csf": self.last_csf,
            "ground_filter": self.last_ground,
        }
