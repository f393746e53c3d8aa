"""The whole stack's configuration: every stage's config under one dotted-path tree.

``StackConfig`` composes the configs that live next to their stages (``ground.csf`` is
``stack.ground.CSFConfig``, ``planning.teb`` is ``stack.planning.TEBConfig``...) plus the runner's rates
and the safety timeouts. One code path serves the YAML presets, ``PATCH /params`` and the viewer's
sliders: :func:`apply_params` validates dotted keys against the models, all or nothing, and
:func:`tunables` lists the leaves with their bounds so the GUI and the REST schema are derived from them.
"""

from __future__ import annotations

import copy
import importlib
import logging
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import annotated_types
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

log = logging.getLogger(__name__)

PRESETS_DIR = Path(__file__).resolve().parents[1] / "settings" / "presets"


def _stage_config(module: str, name: str) -> type[BaseModel]:
    """The stage's own config model; a permissive stand-in while that stage's package is not installed."""
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError):
        log.debug("%s.%s not available: using a permissive stand-in", module, name)
        return type(
            name,
            (BaseModel,),
            {"model_config": ConfigDict(extra="allow"), "__doc__": f"stand-in for {module}.{name}"},
        )


LidarPerceptionConfig = _stage_config("stack.perception", "LidarPerceptionConfig")
MonoPerceptionConfig = _stage_config("stack.perception", "MonoPerceptionConfig")
CSFConfig = _stage_config("stack.ground", "CSFConfig")
ElevationMapConfig = _stage_config("stack.mapping", "ElevationMapConfig")
CostmapConfig = _stage_config("stack.mapping", "CostmapConfig")
AStarConfig = _stage_config("stack.planning", "AStarConfig")
TEBConfig = _stage_config("stack.planning", "TEBConfig")
MPPIConfig = _stage_config("stack.planning", "MPPIConfig")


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
    """Global (A*) and local (TEB, MPPI) planners."""

    astar: AStarConfig = Field(default_factory=AStarConfig, description="global grid A*")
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


class StackConfig(_Section):
    """Every tunable of the stack under one tree (dotted paths such as ``ground.csf.rigidness``)."""

    name: str = Field("default", description="preset this config came from")
    perception: PerceptionSection = Field(default_factory=PerceptionSection, description="perception")
    ground: GroundSection = Field(default_factory=GroundSection, description="ground segmentation")
    mapping: MappingSection = Field(default_factory=MappingSection, description="mapping")
    planning: PlanningSection = Field(default_factory=PlanningSection, description="planning")
    runner: RunnerConfig = Field(default_factory=RunnerConfig, description="rates and latencies")
    safety: SafetyConfig = Field(default_factory=SafetyConfig, description="stop conditions")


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
    return ".".join(str(p) for p in loc if not isinstance(p, int)) or "<root>"


def _validate(data: dict) -> StackConfig:
    try:
        return StackConfig.model_validate(data)
    except ValidationError as err:
        raise ParamError([(_loc_key(e["loc"]), e["msg"]) for e in err.errors()]) from None


def load_preset(
    name: str | Path, *, world: str | None = None, mode: Literal["lidar", "mono"] | None = None
) -> StackConfig:
    """A preset by name (``sim-tuned``, ``real-params``) or path, with ``world_overrides.<world>`` applied.

    Raises ``ParamError`` when the file holds an unknown key or an out-of-range value, ``FileNotFoundError``
    when there is no such preset.
    """
    path = Path(name)
    if not path.suffix:
        path = PRESETS_DIR / f"{name}.yaml"
    if not path.exists():
        raise FileNotFoundError(f"no preset {name!r} (known: {', '.join(list_presets())})")
    data = yaml.safe_load(path.read_text()) or {}
    overrides = data.pop("world_overrides", None) or {}
    data.setdefault("name", path.stem)
    if world is not None and world in overrides:
        data = _deep_merge(data, overrides[world])
    if mode is not None:
        data = _deep_merge(data, {"perception": {"mode": mode}})
    return _validate(data)


def apply_params(config: StackConfig, params: dict[str, Any]) -> StackConfig:
    """A new config with dotted-key ``params`` applied (``{"ground.csf.rigidness": 2}``).

    All or nothing: an unknown key or a value the models refuse raises ``ParamError`` naming the key and
    leaves ``config`` untouched.
    """
    data = config.model_dump()
    unknown = []
    for key, value in params.items():
        parts = key.split(".")
        node = data
        for p in parts[:-1]:
            node = node.get(p) if isinstance(node, dict) else None
            if node is None:
                break
        if not isinstance(node, dict) or parts[-1] not in node or key == "name":
            unknown.append((key, "unknown parameter"))
            continue
        node[parts[-1]] = value
    if unknown:
        raise ParamError(unknown)
    return _validate(data)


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


def _bounds(metadata: list) -> tuple[float | None, float | None]:
    ge = le = None
    for m in metadata:
        if isinstance(m, annotated_types.Ge | annotated_types.Gt):
            ge = float(getattr(m, "ge", getattr(m, "gt", None)))
        if isinstance(m, annotated_types.Le | annotated_types.Lt):
            le = float(getattr(m, "le", getattr(m, "lt", None)))
        if isinstance(m, annotated_types.Interval):
            ge = m.ge if m.ge is not None else m.gt
            le = m.le if m.le is not None else m.lt
    return ge, le


def _kind(annotation: Any) -> tuple[str, tuple | None]:
    origin = typing.get_origin(annotation)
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
            if key == "name":
                continue
            value = getattr(model, name)
            if isinstance(value, BaseModel):
                walk(value, key + ".")
                continue
            kind, choices = _kind(info.annotation)
            ge, le = _bounds(info.metadata)
            default = info.get_default(call_default_factory=True)
            out.append(Tunable(key, kind, value, default, info.description or "", ge, le, choices))
        extra = getattr(model, "__pydantic_extra__", None) or {}
        for name, value in extra.items():  # stand-in configs of stages that are not installed yet
            out.append(Tunable(f"{base}{name}", _kind(type(value))[0], value, value, ""))

    walk(config, prefix)
    return out
