"""``LocalPlannerConfig`` (``planning.local``): which local planner runs, the goal checker's tolerances and
the recovery behaviours applied around every planner."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, field_validator

from stack.planning.local.registry import local_planner_kinds


class RecoveryConfig(BaseModel):
    """The recovery sequence after repeated failed cycles: shorten the horizon, rotate in place, back up,
    re-seed and retry, then abort (off in the paper presets: their runs were aborted instead)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    enabled: bool = Field(False, description="run the recovery sequence (else failures are only reported)")
    after_failures: int = Field(3, ge=1, le=100, description="consecutive failed cycles before recovery")
    lookahead: float = Field(
        2.5,
        gt=0.0,
        le=30.0,
        description="m along the global path: the shortened horizon handed to the planner while recovering, "
        "and the point rotate-in-place turns towards",
    )
    rotate_vel: float = Field(0.5, gt=0.0, le=3.0, description="rad/s for rotate-in-place")
    backup_vel: float = Field(0.3, gt=0.0, le=2.0, description="m/s for backing up")
    backup_dist: float = Field(0.5, gt=0.0, le=3.0, description="m to back up")
    stage_cycles: int = Field(12, ge=1, le=500, description="cycles per recovery stage before the next")


class LocalPlannerConfig(BaseModel):
    """The local planner stage: the planner (``kind``, a registered name whose own section holds its
    settings, e.g. ``planning.teb``), the goal check it shares with the mission manager, and the
    recoveries."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: str = Field("teb", description="local planner (a registered kind, e.g. teb)")
    xy_goal_tolerance: float = Field(
        1.0,
        ge=0.0,
        le=10.0,
        description="m from the robot's centre to the goal itself: inside it the goal "
        "is reached (the local planner stops and the mission succeeds); a goal request may set its own",
    )
    yaw_goal_tolerance: float | None = Field(
        None, ge=0.0, le=3.2, description="rad; checked only for goals that carry a yaw (None: ignore yaw)"
    )
    recovery: RecoveryConfig = Field(default_factory=RecoveryConfig, description="recovery behaviours")

    @field_validator("kind")
    @classmethod
    def _registered(cls, kind: str) -> str:
        known = local_planner_kinds()
        if kind not in known:
            raise ValueError(f"unknown local planner {kind!r} (known: {', '.join(known)})")
        return kind
