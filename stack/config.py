"""The whole stack's configuration: every stage's config under one dotted-path tree.

``StackConfig`` composes the configs that live next to their stages (``ground.csf`` is
``stack.ground.CSFConfig``, ``planning.teb`` is ``stack.planning.TEBConfig``...) plus the runner's rates
and the safety timeouts. One code path serves the YAML presets, ``PATCH /params`` and the viewer's
sliders: :func:`apply_params` validates dotted keys against the models, all or nothing, and
:func:`tunables` lists the leaves with their bounds so the GUI and the REST schema are derived from them.
"""

from __future__ import annotations

import copy
import json
import logging
import math
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import annotated_types
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

from stack.core.robot import RobotModel
from stack.core.source_config import SourceConfig
from stack.ground import CSFConfig
from stack.localization.loop import LocalizationConfig
from stack.mapping import CostmapConfig, ElevationMapConfig
from stack.perception import LidarPerceptionConfig, MonoPerceptionConfig
from stack.planning import AStarConfig, MPPIConfig, TEBConfig
from stack.planning.local import LocalPlannerConfig

log = logging.getLogger(__name__)

PRESETS_DIR = Path(__file__).resolve().parents[1] / "settings" / "presets"


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PerceptionSection(_Section):
    """Which perception path feeds the map, and both paths' configs (a toggle keeps both warm)."""

    mode: Literal["lidar", "mono"] = Field("lidar", description="active perception path")
    lidar: LidarPerceptionConfig = Field(default_factory=LidarPerceptionConfig, description="LiDAR path")
    mono: MonoPerceptionConfig = Field(default_factory=MonoPerceptionConfig, description="monocular path")


class GroundSection(_Section):
    """Ground segmentation."""

    csf: CSFConfig = Field(default_factory=CSFConfig, description="cloth simulation filter")


class MappingSection(_Section):
    """Elevation map and costmap."""

    elevation: ElevationMapConfig = Field(default_factory=ElevationMapConfig, description="elevation map")
    costmap: CostmapConfig = Field(default_factory=CostmapConfig, description="costmap layers")


class PlanningSection(_Section):
    """The global planner (A*), the local planner stage (``local.kind`` picks the planner: ``teb``, ``mppi``)
    and each local planner's own section."""

    astar: AStarConfig = Field(default_factory=AStarConfig, description="global grid A*")
    local: LocalPlannerConfig = Field(
        default_factory=LocalPlannerConfig, description="local planner choice, goal check, recoveries"
    )
    teb: TEBConfig = Field(default_factory=TEBConfig, description="timed elastic band")
    mppi: MPPIConfig = Field(default_factory=MPPIConfig, description="model predictive path integral")


class RunnerConfig(_Section):
    """Stage rates (Hz) and simulated latencies (s). Defaults follow the paper's Jetson measurements
    (perception 20 Hz LiDAR / 10 Hz mono, mapping 16 / 6 Hz, planning 12 Hz)."""

    physics_hz: float = Field(50.0, ge=5.0, le=500.0, description="simulator physics stepping rate")
    lidar_hz: float = Field(10.0, ge=1.0, le=50.0, description="simulated LiDAR sweep rate")
    camera_hz: float = Field(10.0, ge=1.0, le=60.0, description="simulated camera frame rate")
    render_inactive_sensor: bool = Field(False, description="also render the sensor the active mode ignores")
    perception_lidar_hz: float = Field(20.0, ge=0.5, le=100.0, description="perception rate, LiDAR mode")
    perception_mono_hz: float = Field(10.0, ge=0.5, le=100.0, description="perception rate, mono mode")
    mapping_lidar_hz: float = Field(16.0, ge=0.5, le=100.0, description="mapping rate, LiDAR mode")
    mapping_mono_hz: float = Field(6.0, ge=0.5, le=100.0, description="mapping rate, mono mode")
    planning_hz: float = Field(12.0, ge=1.0, le=50.0, description="local planner (TEB) rate")
    global_tick_hz: float = Field(10.0, ge=1.0, le=50.0, description="global stage check rate (blocked path)")
    command_hz: float = Field(25.0, ge=5.0, le=200.0, description="command / safety gate rate")
    mission_hz: float = Field(10.0, ge=1.0, le=50.0, description="goal / mission manager rate")
    perception_lidar_latency_s: float = Field(
        0.05, ge=0.0, le=2.0, description="simulated LiDAR perception latency"
    )
    perception_mono_latency_s: float = Field(
        0.1, ge=0.0, le=2.0, description="simulated mono perception latency"
    )
    mapping_lidar_latency_s: float = Field(
        0.06, ge=0.0, le=2.0, description="simulated mapping latency, LiDAR"
    )
    mapping_mono_latency_s: float = Field(0.16, ge=0.0, le=2.0, description="simulated mapping latency, mono")
    global_latency_s: float = Field(0.05, ge=0.0, le=2.0, description="simulated A* latency")
    planning_latency_s: float = Field(0.08, ge=0.0, le=2.0, description="simulated TEB latency")
    restart_backoff_s: float = Field(
        0.5, ge=0.0, le=10.0, description="wait before restarting a failed stage"
    )


class SafetyConfig(_Section):
    """When the command gate forces a zero velocity."""

    cmd_timeout_s: float = Field(0.5, gt=0.0, le=5.0, description="planner output older than this -> stop")
    perception_timeout_s: float = Field(1.0, gt=0.0, le=10.0, description="perception input older -> stop")
    state_timeout_s: float = Field(0.5, gt=0.0, le=5.0, description="robot state older than this -> stop")
    max_recoveries: int = Field(5, ge=0, le=100, description="failed replans / blocked bands before abort")
    recovery_reset_s: float | None = Field(
        10.0,
        ge=0.0,
        le=3600.0,
        description="s of uninterrupted successful planning (A* and TEB ok) after which the failures counted "
        "towards max_recoveries are forgotten (move_base-like patience: only failures close together "
        "abort); None: never forget, every failure of the goal counts",
    )
    goal_timeout_s: float = Field(600.0, gt=0.0, le=36000.0, description="abort a goal active this long")
    # stage timing, judged by the threaded runner's watchdog (docs/ARCHITECTURE.md, "Stopping")
    slow_factor: float = Field(
        1.5, gt=1.0, le=20.0, description="a stage whose steps take longer than this many periods is slow"
    )
    slow_speed_scale: float = Field(
        0.5, ge=0.0, le=1.0, description="factor on the commanded speed while any stage is slow"
    )
    stall_factor: float = Field(
        3.0, gt=1.0, le=100.0, description="a step not returned after this many periods stalls its stage"
    )
    stall_min_s: float = Field(
        0.5, gt=0.0, le=30.0, description="a stage is stalled only after at least this many s in one step"
    )
    stall_max_s: float = Field(
        5.0,
        gt=0.0,
        le=300.0,
        description="a stage whose recent steps were long (CPU pressure) is stalled after stall_factor x its "
        "longest recent step, but never later than this many s in one step",
    )
    watchdog_hz: float = Field(50.0, ge=5.0, le=500.0, description="how often the watchdog checks stages")
    heartbeat_timeout_s: float | None = Field(
        None,
        gt=0.0,
        le=10.0,
        description="deadman: stop and disarm when the operator's heartbeat is older than this (s) while "
        "armed; None: 1.0 s where arming is required, else no deadman",
    )
    require_arm: bool | None = Field(
        None,
        description="the robot moves only after an operator arms it (POST /drive/arm); None: the source "
        "decides (required for a live ROS 2 robot, not for the simulator or a replay); fixed for a run",
    )
    no_path_abort_s: float = Field(
        30.0,
        gt=0.0,
        le=3600.0,
        description="abort a goal for which the global planner has found no path for this long (s), "
        "whatever the recovery count: an unreachable goal is never driven after for minutes",
    )
    map_timeout_s: float = Field(
        1.0,
        gt=0.0,
        le=10.0,
        description="a costmap older than this (s), or one that does not cover the robot, is stale: the "
        "robot waits for a fresh one, and the global planner's 'no path' on it does not count toward an "
        "abort (a mapping stage that fell behind never aborts a goal)",
    )
    goal_map_margin_m: float = Field(
        0.0,
        ge=0.0,
        le=100.0,
        description="how far outside the global map's square (m) a goal or waypoint may lie; goals "
        "farther out are refused (the global planner cannot plan there)",
    )


class StackConfig(_Section):
    """Every tunable of the stack under one tree (dotted paths such as ``ground.csf.rigidness``)."""

    name: str = Field("default", description="preset this config came from")
    robot: RobotModel = Field(default_factory=RobotModel, description="the robot (fixed for a run)")
    source: SourceConfig = Field(default_factory=SourceConfig, description="sim | replay (fixed for a run)")
    perception: PerceptionSection = Field(default_factory=PerceptionSection, description="perception")
    ground: GroundSection = Field(default_factory=GroundSection, description="ground segmentation")
    mapping: MappingSection = Field(default_factory=MappingSection, description="mapping")
    planning: PlanningSection = Field(default_factory=PlanningSection, description="planning")
    runner: RunnerConfig = Field(default_factory=RunnerConfig, description="rates and latencies")
    safety: SafetyConfig = Field(default_factory=SafetyConfig, description="stop conditions")
    localization: LocalizationConfig = Field(
        default_factory=LocalizationConfig, description="the pose the stages use: truth or EKF"
    )

    @model_validator(mode="after")
    def _planner_within_robot_limits(self) -> StackConfig:
        """Refuse a local planner's limit above the robot's (the command gate would clamp what it plans):
        every registered planner's section, so a later switch of ``planning.local.kind`` cannot exceed it."""
        errors = [
            InitErrorDetails(
                type=PydanticCustomError(
                    "robot_limit",
                    "above the robot's {limit} ({value})",
                    {"limit": lim.robot_field, "value": lim.robot_value},
                ),
                loc=(*lim.section.split("."), lim.key),
                input=lim.value,
            )
            for lim in planner_limits(self)
            if lim.exceeded
        ]
        if errors:
            raise ValidationError.from_exception_data(type(self).__name__, errors)
        return self


@dataclass(frozen=True)
class PlannerLimit:
    """One local-planner limit against the robot's: ``section`` (dotted) ``key`` holds ``value``, whose
    magnitude may not exceed the robot's ``robot_field`` = ``robot_value``."""

    section: str
    key: str
    value: float
    robot_field: str
    robot_value: float

    @property
    def exceeded(self) -> bool:
        return abs(self.value) > self.robot_value

    @property
    def clamped(self) -> float:
        """The value lowered to the robot's limit, its sign kept."""
        return self.value if not self.exceeded else math.copysign(self.robot_value, self.value)


def planner_limits(config: StackConfig) -> list[PlannerLimit]:
    """Every registered local planner's limits against ``config.robot``'s (see ``register_local_planner``)."""
    from stack.planning.local.registry import registered_planners

    out = []
    for entry in registered_planners():
        section: Any = config
        for part in entry.config_section.split("."):
            section = getattr(section, part)
        for key, field in entry.limits:
            robot_value = float(getattr(config.robot, field))
            value = float(getattr(section, key))
            out.append(PlannerLimit(entry.config_section, key, value, field, robot_value))
    return out


#: Leaves outside ``robot`` / ``source`` that are fixed for a run: a live change could let the robot move
#: without an armed operator.
FIXED_KEYS = frozenset({"safety.require_arm"})


class ParamError(ValueError):
    """A rejected parameter change; ``key`` is the dotted path at fault (``errors`` lists all of them)."""

    def __init__(self, errors: list[tuple[str, str]]):
        self.errors = errors
        self.key = errors[0][0]
        super().__init__("; ".join(f"{k}: {m}" for k, m in errors))


def list_presets() -> list[str]:
    """Names of the presets in ``settings/presets``."""
    return sorted(p.stem for p in PRESETS_DIR.glob("*.yaml"))


def _deep_merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = _deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _loc_key(loc: tuple) -> str:
    """The dotted key of a pydantic error location: the config fields along it, without list indices or
    the union branch names pydantic appends below a leaf (``input_size.constrained-int``)."""
    parts: list[str] = []
    model: Any = StackConfig
    for p in loc:
        if isinstance(p, int):
            continue
        if model is None:
            break
        parts.append(str(p))
        info = model.model_fields.get(p)
        if info is None:
            break
        ann = info.annotation
        model = ann if isinstance(ann, type) and issubclass(ann, BaseModel) else None
    return ".".join(parts) or "<root>"


#: Largest maps :func:`check_map_budget` accepts, in cells: the robot-centric elevation map (about ten
#: float32 layers: 2048 x 2048 cells ~ 170 MB) and the global height map (two float32 layers plus the
#: inflated costs: 4096 x 4096 cells ~ 150 MB plus planner scratch).
MAX_LOCAL_MAP_CELLS = 2048**2
MAX_GLOBAL_MAP_CELLS = 4096**2


def check_map_budget(config: StackConfig) -> None:
    """``ParamError`` naming both keys when a map's side / resolution would need more cells than
    :data:`MAX_LOCAL_MAP_CELLS` / :data:`MAX_GLOBAL_MAP_CELLS` (each key alone is within its bounds, their
    ratio squared is what allocates memory)."""
    elev, cost = config.mapping.elevation, config.mapping.costmap
    errors = []
    for length_key, length, limit in (
        ("mapping.elevation.length", elev.length, MAX_LOCAL_MAP_CELLS),
        ("mapping.costmap.global_length", cost.global_length, MAX_GLOBAL_MAP_CELLS),
    ):
        side = round(length / elev.resolution)
        if side * side > limit:
            msg = (
                f"{length:g} m at {elev.resolution:g} m cells is {side} x {side} cells, more than the "
                f"{limit:,} cells memory budget: raise mapping.elevation.resolution or lower {length_key}"
            )
            errors += [(length_key, msg), ("mapping.elevation.resolution", msg)]
    if errors:
        raise ParamError(errors)


def _validate(data: dict, *, strict: bool = False) -> StackConfig:
    try:
        if strict:  # JSON semantics: arrays are tuples, but "5" and false are not numbers
            config = StackConfig.model_validate_json(json.dumps(data), strict=True)
        else:
            config = StackConfig.model_validate(data)
    except ValidationError as err:
        errors = [(_loc_key(e["loc"]), e["msg"]) for e in err.errors()]
        raise ParamError(list(dict.fromkeys(errors))) from None
    check_map_budget(config)
    return config


def check_model_path(config: StackConfig) -> None:
    """``ParamError`` on ``perception.mono.model_path`` when the depth network it names cannot be loaded
    (missing, not a model folder / file, unreadable header), or when ``depth_model`` is the real network and
    no path is set: checked before a change is accepted, so perception never fails on it later."""
    from stack.perception.mono.depth_anything import check_model_files

    mono = config.perception.mono
    if mono.model_path is None:
        if mono.depth_model == "depth_anything_v2":
            raise ParamError([("perception.mono.model_path", "depth_anything_v2 needs a model_path")])
        return
    try:
        check_model_files(mono.model_path)
    except (OSError, ValueError) as err:
        raise ParamError([("perception.mono.model_path", str(err))]) from None


def preset_path(name: str | Path, *, relative_to: Path | None = None) -> Path:
    """The file of preset ``name``: a bare name is ``settings/presets/<name>.yaml``; a path is taken as
    given, a relative one from ``relative_to`` when set (a ``base`` is relative to the preset naming it)."""
    path = Path(name)
    if not path.suffix:
        return PRESETS_DIR / f"{name}.yaml"
    if relative_to is not None and not path.is_absolute():
        return relative_to / path
    return path


#: Most presets in one ``base`` chain (a preset naming itself, directly or not, is refused before this).
MAX_PRESET_DEPTH = 8


def _preset_data(path: Path, seen: tuple[Path, ...] = ()) -> dict:
    """A preset file's mapping with its ``base`` chain resolved: ``base: NAME`` (a preset of
    ``settings/presets`` or a path, relative to this file's folder) is loaded first and this file's keys are
    merged over it, sections key by key. The base's ``world_overrides`` are not inherited: a preset that
    names a base states every world-specific value itself."""
    if path.resolve() in seen or len(seen) >= MAX_PRESET_DEPTH:
        chain = " -> ".join(p.stem for p in (*seen, path))
        raise ParamError([("base", f"preset base chain loops or is too deep: {chain}")])
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise ParamError([("preset", f"{path.name} does not hold a mapping of parameters")])
    base = data.pop("base", None)
    if base is None:
        return data
    base_path = preset_path(str(base), relative_to=path.parent)
    if not base_path.exists():
        raise ParamError([("base", f"no preset {base!r} (known: {', '.join(list_presets())})")])
    parent = _preset_data(base_path, (*seen, path.resolve()))
    parent.pop("world_overrides", None)
    parent.pop("name", None)
    return _deep_merge(parent, data)


def load_preset(
    name: str | Path, *, world: str | None = None, mode: Literal["lidar", "mono"] | None = None
) -> StackConfig:
    """A preset by name (``sim-tuned``, ``real-params``) or path, with ``world_overrides.<world>`` applied.

    Raises ``ParamError`` when the file holds an unknown key or an out-of-range value, ``FileNotFoundError``
    when there is no such preset.
    """
    path = preset_path(name)
    if not path.exists():
        raise FileNotFoundError(f"no preset {name!r} (known: {', '.join(list_presets())})")
    data = _preset_data(path)
    overrides = data.pop("world_overrides", None) or {}
    data.setdefault("name", path.stem)
    if world is not None and world in overrides:
        data = _deep_merge(data, overrides[world])
    if mode is not None:
        data = _deep_merge(data, {"perception": {"mode": mode}})
    return _validate(data)


def apply_params(config: StackConfig, params: dict[str, Any], *, strict: bool = False) -> StackConfig:
    """A new config with dotted-key ``params`` applied (``{"ground.csf.rigidness": 2}``).

    ``strict``: the values are JSON data validated without coercion (REST: ``"2"`` or ``true`` is not a
    number); otherwise pydantic's lax mode (YAML presets, the viewer's controls).

    All or nothing: an unknown key, a section key (``{"planning.teb": {...}}``, which would reset the
    section's other fields), a value the models refuse, a map over the memory budget or a depth model that
    cannot be loaded raises ``ParamError`` naming the key and leaves ``config`` untouched.
    """
    data = config.model_dump(mode="json" if strict else "python")
    unknown = []
    for key, value in params.items():
        parts = key.split(".")
        if parts[0] in ("robot", "source") or key in FIXED_KEYS:
            unknown.append((key, f"{key} is fixed for a run (set it at start)"))
            continue
        node = data
        for p in parts[:-1]:
            node = node.get(p) if isinstance(node, dict) else None
            if node is None:
                break
        if not isinstance(node, dict) or parts[-1] not in node or key == "name":
            unknown.append((key, "unknown parameter"))
            continue
        if isinstance(node[parts[-1]], dict):
            unknown.append((key, "a section, not a parameter: give each field as a dotted key"))
            continue
        node[parts[-1]] = value
    if unknown:
        raise ParamError(unknown)
    new = _validate(data, strict=strict)
    mono_keys = ("perception.mono.model_path", "perception.mono.depth_model")
    if any(k in params for k in mono_keys):
        check_model_path(new)
    return new


def get_param(config: StackConfig, key: str) -> Any:
    """The value at a dotted key (``ParamError`` when unknown)."""
    node: Any = config
    for p in key.split("."):
        extra = getattr(node, "__pydantic_extra__", None) or {}
        if not isinstance(node, BaseModel) or (p not in type(node).model_fields and p not in extra):
            raise ParamError([(key, "unknown parameter")])
        node = getattr(node, p)
    return node


@dataclass(frozen=True)
class Tunable:
    """One leaf of the config tree: what a GUI control or a REST schema needs to know."""

    key: str
    type: Literal["float", "int", "bool", "choice", "str", "list"]
    value: Any
    default: Any
    description: str
    ge: float | None = None
    le: float | None = None
    choices: tuple[Any, ...] | None = None
    #: ``ge`` / ``le`` themselves are refused (the model says ``gt`` / ``lt``)
    exclusive_min: bool = False
    exclusive_max: bool = False


@dataclass(frozen=True)
class _Bounds:
    ge: float | None = None
    le: float | None = None
    exclusive_min: bool = False
    exclusive_max: bool = False


def _bounds(metadata: list) -> _Bounds:
    ge = le = None
    xmin = xmax = False
    for m in metadata:
        if isinstance(m, annotated_types.Ge):
            ge, xmin = float(m.ge), False
        if isinstance(m, annotated_types.Gt):
            ge, xmin = float(m.gt), True
        if isinstance(m, annotated_types.Le):
            le, xmax = float(m.le), False
        if isinstance(m, annotated_types.Lt):
            le, xmax = float(m.lt), True
        if isinstance(m, annotated_types.Interval):
            if m.ge is not None or m.gt is not None:
                ge, xmin = float(m.ge if m.ge is not None else m.gt), m.ge is None
            if m.le is not None or m.lt is not None:
                le, xmax = float(m.le if m.le is not None else m.lt), m.le is None
    return _Bounds(ge, le, xmin, xmax)


def _leaf_metadata(annotation: Any) -> list:
    """Constraints declared on the first member of a union (``Annotated[int, Field(ge=14)] | tuple``)."""
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        return _leaf_metadata(args[0]) if args else []
    if typing.get_origin(annotation) is typing.Annotated:
        meta = []
        for extra in typing.get_args(annotation)[1:]:
            meta.extend(getattr(extra, "metadata", [extra]))
        return meta
    return []


def _kind(annotation: Any) -> tuple[str, tuple | None]:
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _kind(typing.get_args(annotation)[0])
    if origin is Literal:
        return "choice", typing.get_args(annotation)
    if origin in (list, tuple) or annotation in (list, tuple):
        return "list", None
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        return _kind(args[0]) if args else ("str", None)
    if annotation is bool:
        return "bool", None
    if annotation is int:
        return "int", None
    if annotation is float:
        return "float", None
    return "str", None


def tunables(config: StackConfig, *, prefix: str = "") -> list[Tunable]:
    """Every leaf of ``config`` (depth first, declaration order): type, bounds, choices, description."""
    out: list[Tunable] = []

    def walk(model: BaseModel, base: str) -> None:
        for name, info in type(model).model_fields.items():
            key = f"{base}{name}"
            if key in ("name", "robot", "source") or key in FIXED_KEYS:  # fixed for a run, not tunables
                continue
            value = getattr(model, name)
            if isinstance(value, BaseModel):
                walk(value, key + ".")
                continue
            kind, choices = _kind(info.annotation)
            b = _bounds(info.metadata or _leaf_metadata(info.annotation))
            default = info.get_default(call_default_factory=True)
            out.append(
                Tunable(
                    key,
                    kind,
                    value,
                    default,
                    info.description or "",
                    b.ge,
                    b.le,
                    choices,
                    b.exclusive_min,
                    b.exclusive_max,
                )
            )
        extra = getattr(model, "__pydantic_extra__", None) or {}
        for name, value in extra.items():  # stand-in configs of stages that are not installed yet
            out.append(Tunable(f"{base}{name}", _kind(type(value))[0], value, value, ""))

    walk(config, prefix)
    return out
