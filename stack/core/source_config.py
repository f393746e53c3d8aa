"""Which stage feeds the pipeline its robot state and sensor data (``StackConfig.source``)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator


class SourceConfig(BaseModel):
    """``sim``: the built-in simulator (closed loop); ``replay``: a recorded drive (ROS 1 / ROS 2 bag or
    MCAP) played through the pipeline, open loop (commands are computed, shown and recorded, never applied);
    ``ros2``: a live ROS 2 robot over DDS (closed loop: ``cmd`` is published on its ``cmd_vel``), its topics
    and DDS settings from the robot file. Fixed for a run, like the robot."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: Literal["sim", "replay", "ros2"] = Field(
        "sim", description="the source stage: simulator, recording or live ROS 2 robot"
    )
    path: str | None = Field(None, description="replay: the recording (ROS 1 .bag, ROS 2 bag folder, .mcap)")
    rate: float = Field(
        1.0,
        ge=0.0,
        le=100.0,
        description="replay speed: 1.0 = the recording's rate, N = N times faster; 0 = the recording's "
        "clock as runner time (the stepped runner then runs as fast as the stages allow)",
    )
    loop: bool = Field(False, description="replay: start over at the end of the recording")
    robot: str | None = Field(
        None,
        description="robot file (settings/robots/*.yaml) naming topics, frames and extrinsics (replay "
        "default: settings/robots/sim.yaml; ros2: required)",
    )

    @model_validator(mode="after")
    def _replay_has_path(self) -> SourceConfig:
        if self.kind == "replay" and not self.path:
            raise ValueError("source.kind replay needs source.path (the recording)")
        if self.kind == "ros2" and not self.robot:
            raise ValueError("source.kind ros2 needs source.robot (the robot file naming its topics)")
        return self
