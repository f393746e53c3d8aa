"""Request and response models of the REST API (pydantic; OpenAPI at ``/docs``)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field


class _Strict(BaseModel):
    """Request bodies: unknown fields refused, and strict types (``false`` or ``"5"`` is not a number)."""

    model_config = ConfigDict(extra="forbid", strict=True)


class GoalRequest(_Strict):
    """A navigation goal (map -> odom is the identity: both frames give the same point)."""

    x: float = Field(ge=-1e4, le=1e4, description="goal x (m)")
    y: float = Field(ge=-1e4, le=1e4, description="goal y (m)")
    frame: Literal["odom", "map"] = Field("odom", description="frame of x, y")
    tolerance: float | None = Field(
        None, gt=0.0, le=50.0, description="success radius (m); default TEB xy tolerance"
    )


class Accepted(BaseModel):
    id: str
    state: str = "active"


class GoalResponse(BaseModel):
    """NavigateToPose-like result and feedback."""

    id: str
    x: float
    y: float
    frame: str
    tolerance: float
    state: Literal["active", "succeeded", "aborted", "canceled"]
    reason: str = ""
    distance_remaining: float | None = None
    eta_s: float | None = Field(None, description="estimated time remaining (s)")
    recoveries: int = 0
    t_start: float | None = None
    t_end: float | None = None
    mission_id: str | None = None
    waypoint_index: int | None = None


class Waypoint(_Strict):
    x: float = Field(ge=-1e4, le=1e4)
    y: float = Field(ge=-1e4, le=1e4)


class MissionRequest(_Strict):
    waypoints: list[Waypoint] = Field(min_length=1, max_length=1000, description="visited in order")
    loop: bool = Field(False, description="start over after the last waypoint")
    frame: Literal["odom", "map"] = "odom"
    tolerance: float | None = Field(None, gt=0.0, le=50.0)


class MissionResponse(BaseModel):
    id: str
    waypoints: list[Annotated[list[float], Field(min_length=2, max_length=2)]] = Field(
        description="[x, y] pairs (m), in visiting order"
    )
    loop: bool
    state: Literal["active", "succeeded", "aborted", "canceled"]
    index: int
    laps: int
    reason: str = ""
    goal_ids: list[str] = []


class ModeRequest(_Strict):
    perception: Literal["lidar", "mono"]


class ModeResponse(BaseModel):
    perception: Literal["lidar", "mono"]
    depth_model: str | None = None


class ParamsResponse(BaseModel):
    """Every tunable as a dotted key; ``version`` increases with each accepted change."""

    preset: str
    version: int
    values: dict[str, Any]


class TunableModel(BaseModel):
    key: str
    type: str
    value: Any
    default: Any
    description: str
    ge: float | None = Field(None, description="lower bound (refused itself when exclusive_min)")
    le: float | None = Field(None, description="upper bound (refused itself when exclusive_max)")
    choices: list[Any] | None = None
    exclusive_min: bool = False
    exclusive_max: bool = False


class PresetRequest(_Strict):
    name: str = Field(min_length=1, max_length=100, description="preset name (see GET /params/presets)")


class ResetRequest(_Strict):
    world: str | None = Field(None, min_length=1, max_length=300, description="built-in name or world file")
    seed: int | None = Field(None, ge=0, le=2**31 - 1)


class WorldsResponse(BaseModel):
    worlds: list[str]
    current: str


class FieldError(BaseModel):
    field: str = Field(description="dotted path of the offending field, parameter or key")
    message: str


class ErrorResponse(BaseModel):
    """Every 4xx body: ``detail`` (one line), ``field`` (the first field at fault), ``errors`` (all)."""

    detail: str
    field: str | None = None
    errors: list[FieldError] = []


class MissionsResponse(BaseModel):
    """Every mission the manager keeps (the active one and the most recent finished ones)."""

    missions: list[MissionResponse]


class PresetSaveRequest(_Strict):
    name: str = Field(
        min_length=1,
        max_length=64,
        pattern=r"^[A-Za-z0-9][A-Za-z0-9_-]*$",
        description="user preset name: letters, digits, '-' and '_' (a built-in name is refused)",
    )


class ArmRequest(_Strict):
    """Arming takes no options: an unknown field is refused (422 naming it), so a misspelt setting never
    arms a robot on values the operator did not mean."""


class DriveResponse(BaseModel):
    """The robot's arming state and the operator's deadman (as ``/status`` ``drive`` shows them)."""

    required: bool = Field(description="the robot moves only once armed (a live robot; safety.require_arm)")
    armed: bool = Field(description="the command gate passes commands")
    reason: str | None = Field(
        None, description="why it is disarmed: not_armed, operator_stop, heartbeat_lapsed, ...; None: armed"
    )
    heartbeat_age_s: float | None = Field(
        None, description="s since the deadman was renewed (a heartbeat or the arm); None: never"
    )
    heartbeat_timeout_s: float | None = Field(
        None, description="the deadman in force: renew within this (s) while armed; None: no deadman"
    )


class StopResponse(BaseModel):
    """What a stop leaves: the robot disarmed by the operator (zero from the gate's next tick)."""

    armed: Literal[False] = False
    reason: Literal["operator_stop"] = "operator_stop"
