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


class ManoeuvreConfig(BaseModel):
    """Manoeuvres for a skid-steer robot where the footprint cannot turn forward: rotation in place (only
    when the footprint swept by the turn is free) and short reversing along an arc (only when the footprint
    along it is free), started when the planner fails repeatedly or the robot makes no progress while the
    path ahead lies well off its heading; the planner is re-seeded after each (off in the paper presets)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    enabled: bool = Field(
        False, description="run manoeuvres when the robot is stuck facing away from the path"
    )
    after_failures: int = Field(
        3, ge=1, le=100, description="consecutive failed planning cycles (any reason) that start a manoeuvre"
    )
    stall_cycles: int = Field(
        36,
        ge=2,
        le=1000,
        description="cycles without progress that start a manoeuvre: the robot moved less than stall_dist "
        "and turned less than stall_yaw while the path ahead is min_heading_error off the heading, or moved "
        "less than stall_dist (however it turned) while after_failures of them failed",
    )
    stall_dist: float = Field(0.15, ge=0.0, le=5.0, description="m; see stall_cycles")
    stall_yaw: float = Field(0.2, ge=0.0, le=3.2, description="rad; see stall_cycles")
    min_heading_error: float = Field(
        0.5,
        ge=0.0,
        le=3.2,
        description="rad between the robot's heading and the path ahead below which a stall starts no "
        "manoeuvre (the planner is left to find its way forward)",
    )
    lookahead: float = Field(
        2.5, gt=0.0, le=30.0, description="m along the global path to the point the robot turns to face"
    )
    rotate_vel: float = Field(0.6, gt=0.0, le=3.0, description="rad/s of the rotation in place")
    reverse_vel: float = Field(0.3, gt=0.0, le=2.0, description="m/s of reversing")
    reverse_dist: float = Field(1.2, gt=0.0, le=5.0, description="m, longest reversing manoeuvre")
    reverse_curvature: float = Field(
        0.6,
        ge=0.0,
        le=3.0,
        description="1/m; reversing tries the straight line and arcs of this curvature to either side",
    )
    max_cycles: int = Field(
        80, ge=1, le=2000, description="cycles a manoeuvre may last before the planner takes over again"
    )
    max_in_a_row: int = Field(
        4,
        ge=1,
        le=100,
        description="manoeuvres without the planner driving in between (a cycle moving the robot by "
        "stall_dist) before they stop being tried until it has",
    )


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
    manoeuvre: ManoeuvreConfig = Field(
        default_factory=ManoeuvreConfig, description="rotation in place and reversing in tight spots"
    )

    @field_validator("kind")
    @classmethod
    def _registered(cls, kind: str) -> str:
        known = local_planner_kinds()
        if kind not in known:
            raise ValueError(f"unknown local planner {kind!r} (known: {', '.join(known)})")
        return kind
