"""Procedural worlds: seven families of layouts, checked feasible for the robot by an SE(2) search."""

from __future__ import annotations

from stack.worlds.generate.feasibility import (
    FeasibilityConfig,
    FeasibilityResult,
    Reachability,
    check_feasible,
    reachability,
)
from stack.worlds.generate.generator import (
    GOAL_DISTANCES,
    GeneratedWorld,
    InfeasibleWorldError,
    derive_seed,
    generate,
    generate_world,
    write_world,
)
from stack.worlds.generate.params import FAMILIES, FAMILY_RANGES, Family, ParamRange, draw_params

__all__ = [
    "FAMILIES",
    "FAMILY_RANGES",
    "GOAL_DISTANCES",
    "FeasibilityConfig",
    "FeasibilityResult",
    "Family",
    "GeneratedWorld",
    "InfeasibleWorldError",
    "ParamRange",
    "Reachability",
    "check_feasible",
    "derive_seed",
    "draw_params",
    "generate",
    "generate_world",
    "reachability",
    "write_world",
]
