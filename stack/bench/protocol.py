"""The paper's benchmark protocol: configurations, per-run seeds, start jitter, timeouts, episode specs.

Configurations: ``lidar-sim-tuned`` (the sim-tuned preset with its per-world overrides),
``lidar-real-params`` and ``mono-stcd`` (the real-params preset, monocular perception with STCD sparse points)
are the paper's; ``lidar-real-params-ekf`` is real-params with the EKF in the loop (``localization.kind:
ekf``: the stages drive on the estimate, the run is scored on the true pose) and ``lidar-real-params-mppi``
real-params with the MPPI local planner instead of TEB; ``lidar-real-params-manoeuvre`` real-params with the
tight-spot manoeuvres on (rotation in place and short reversing as a recovery, ``planning.local.manoeuvre``),
beside ``lidar-real-params`` as the paper ran it (forward only); ``lidar-real-params-veg`` and
``mono-stcd-veg`` with traversable vegetation on (``mapping.costmap.vegetation_cost``: high grass costs
:data:`VEGETATION_COST` instead of being lethal). ``lidar-all-terrain`` and ``mono-all-terrain`` run the
``all-terrain`` preset, one configuration per sensor for any terrain (no per-world values; the adaptive
cloth, the slope term and the manoeuvres on), beside the paper rows.
Mono variants toggle the edge mask and the scale/shift smoothing (the paper's Table IV).
"""

from __future__ import annotations

import math
import zlib
from dataclasses import asdict, dataclass
from typing import Literal

import numpy as np

from stack.config import StackConfig, apply_params, load_preset

ConfigName = Literal[
    "lidar-sim-tuned",
    "lidar-real-params",
    "lidar-real-params-ekf",
    "lidar-real-params-mppi",
    "lidar-real-params-manoeuvre",
    "mono-stcd",
    "lidar-real-params-veg",
    "mono-stcd-veg",
    "lidar-all-terrain",
    "mono-all-terrain",
]
CONFIG_NAMES: tuple[ConfigName, ...] = (
    "lidar-sim-tuned",
    "lidar-real-params",
    "lidar-real-params-ekf",
    "lidar-real-params-mppi",
    "lidar-real-params-manoeuvre",
    "mono-stcd",
    "lidar-real-params-veg",
    "mono-stcd-veg",
    "lidar-all-terrain",
    "mono-all-terrain",
)
#: What ``bench`` runs without ``--configs``: every configuration but the manoeuvre and vegetation rows,
#: which are measured on their own until they are in the presets.
DEFAULT_CONFIGS: tuple[ConfigName, ...] = tuple(
    c
    for c in CONFIG_NAMES
    if c not in ("lidar-real-params-manoeuvre", "lidar-real-params-veg", "mono-stcd-veg")
)
#: The vegetation configurations' cost of a traversable-vegetation cell (Nav2 scale: a detour through free
#: cells up to about twice as long is preferred by A*, grass is still far from lethal).
VEGETATION_COST = 100

#: configuration -> (preset, perception mode)
_PRESETS: dict[str, tuple[str, Literal["lidar", "mono"]]] = {
    "lidar-sim-tuned": ("sim-tuned", "lidar"),
    "lidar-real-params": ("real-params", "lidar"),
    "lidar-real-params-ekf": ("real-params", "lidar"),
    "mono-stcd": ("real-params", "mono"),
    "lidar-real-params-mppi": ("real-params", "lidar"),
    "lidar-real-params-manoeuvre": ("real-params", "lidar"),
    "lidar-real-params-veg": ("real-params", "lidar"),
    "mono-stcd-veg": ("real-params", "mono"),
    "lidar-all-terrain": ("all-terrain", "lidar"),
    "mono-all-terrain": ("all-terrain", "mono"),
}

#: configuration -> dotted parameters applied on top of its preset
_OVERLAYS: dict[str, dict[str, object]] = {
    "lidar-real-params-ekf": {"localization.kind": "ekf"},
    "lidar-real-params-mppi": {"planning.local.kind": "mppi"},
    "lidar-real-params-manoeuvre": {"planning.local.manoeuvre.enabled": True},
    "lidar-real-params-veg": {"mapping.costmap.vegetation_cost": VEGETATION_COST},
    "mono-stcd-veg": {"mapping.costmap.vegetation_cost": VEGETATION_COST},
}

#: The paper's four ablation variants (Table IV): (edge mask, smoothing).
ABLATION_VARIANTS: tuple[tuple[bool, bool], ...] = (
    (False, False),
    (False, True),
    (True, False),
    (True, True),
)


@dataclass(frozen=True)
class Protocol:
    """Parameters of the protocol shared by every run (defaults: the paper's / the issue's)."""

    success_radius: float = 2.0  # m, final position to goal
    dr_delta: float = 2.0  # m, DR: robot positions this close to the reference count
    timeout_factor: float = 3.0  # timeout = factor * l* / timeout_speed + timeout_margin_s
    timeout_speed: float = 1.0  # m/s
    timeout_margin_s: float = 30.0
    jitter_xy: float = 0.2  # m, uniform in [-j, j] on x and on y
    jitter_yaw_deg: float = 3.0  # deg, uniform in [-j, j]
    stop_speed: float = 0.05  # m/s: the robot counts as stopped below this
    settle_s: float = 5.0  # s: longest wait for the robot to stop after the goal is reached
    record_dt: float = 0.1  # s: trajectory sampling

    def timeout_s(self, reference_length: float) -> float:
        """3 x l* / (1 m/s) + 30 s by default."""
        return self.timeout_factor * reference_length / self.timeout_speed + self.timeout_margin_s


@dataclass(frozen=True)
class EpisodeSpec:
    """One run: configuration (+ mono variant), world (name or path), goal name, run index and seed."""

    config: ConfigName
    world: str
    goal: str
    run: int
    seed: int
    edge_mask: bool | None = None  # mono only; None = the preset's value
    smoothing: bool | None = None  # mono only; None = the preset's value

    @property
    def label(self) -> str:
        """Configuration label including the mono variant (``mono-stcd[edge=off,smooth=on]``)."""
        return config_label(self.config, self.edge_mask, self.smoothing)

    def as_dict(self) -> dict:
        return asdict(self)


def config_label(config: str, edge_mask: bool | None, smoothing: bool | None) -> str:
    """A configuration's display/grouping name."""
    if not config.startswith("mono") or (edge_mask is None and smoothing is None):
        return config
    parts = []
    if edge_mask is not None:
        parts.append(f"edge={'on' if edge_mask else 'off'}")
    if smoothing is not None:
        parts.append(f"smooth={'on' if smoothing else 'off'}")
    return f"{config}[{','.join(parts)}]"


def run_seed(base_seed: int, world: str, goal: str, run: int) -> int:
    """The seed of run ``run`` in (world, goal): shared by all configurations (common random numbers, so
    configurations are compared on the same noise and the same start jitter)."""
    return zlib.crc32(f"{base_seed}|{world}|{goal}|{run}".encode()) & 0x7FFFFFFF


def start_jitter(seed: int, protocol: Protocol | None = None) -> tuple[float, float, float]:
    """(dx, dy, dyaw) of the start pose for a run: uniform +-0.2 m, +-0.2 m, +-3 deg by default."""
    p = protocol or Protocol()
    rng = np.random.default_rng([seed, 0x57A27])
    dx, dy = rng.uniform(-p.jitter_xy, p.jitter_xy, size=2)
    dyaw = math.radians(float(rng.uniform(-p.jitter_yaw_deg, p.jitter_yaw_deg)))
    return float(dx), float(dy), dyaw


def stack_config(
    config: ConfigName, world_name: str, *, edge_mask: bool | None = None, smoothing: bool | None = None
) -> StackConfig:
    """The stack configuration of a benchmark configuration in world ``world_name`` (its overrides apply)."""
    if config not in _PRESETS:
        raise ValueError(f"unknown configuration {config!r}; known: {', '.join(CONFIG_NAMES)}")
    preset, mode = _PRESETS[config]
    cfg = load_preset(preset, world=world_name, mode=mode)
    params: dict[str, object] = dict(_OVERLAYS.get(config, {}))
    if mode == "mono":
        params["perception.mono.sparse_source"] = "stcd"
        if edge_mask is not None:
            params["perception.mono.edge_mask"] = bool(edge_mask)
        if smoothing is not None:
            params["perception.mono.smoothing"] = bool(smoothing)
    return apply_params(cfg, params) if params else cfg


def episode_specs(
    configs: list[tuple[ConfigName, bool | None, bool | None]],
    worlds: list[str],
    goals: list[str],
    runs: int,
    base_seed: int = 0,
) -> list[EpisodeSpec]:
    """Every run of the benchmark, in a fixed order (world, goal, configuration, run)."""
    out = []
    for world in worlds:
        for goal in goals:
            for config, edge, smooth in configs:
                for k in range(runs):
                    seed = run_seed(base_seed, world, goal, k)
                    out.append(EpisodeSpec(config, world, goal, k, seed, edge, smooth))
    return out
