"""Colours and marker styles shared by the top-view figures (worlds, benchmark runs)."""

from __future__ import annotations

from typing import Literal

#: How a trajectory ended; picks its end marker.
TrajectoryEnd = Literal["none", "success", "collision", "abort", "timeout"]

#: Per-goal colours (paper goals first, then a cycle for user goals).
GOAL_COLORS = {"10m": "#1f77b4", "20m": "#d62728", "30m": "#9467bd"}
_CYCLE = ("#ff7f0e", "#17becf", "#e377c2", "#8c564b", "#bcbd22", "#2ca02c")

FLAT_GROUND = "#f1ede4"
CUBE = "#5b5b5b"
BOX = "#7a6f63"
WALL = "#2f2f2f"
ROCK_FACE = "#9c8f80"
ROCK_EDGE = "#4d4339"
CROWN_FACE = "#7fbf6a"
CROWN_EDGE = "#3f7f3a"
TRUNK = "#4a2c12"
GRASS_FACE = "#b8e07a"
GRASS_EDGE = "#3d8b22"
START = "#111111"

#: End marker per outcome: (matplotlib marker, face colour, size).
END_MARKERS: dict[str, tuple[str, str, float]] = {
    "success": ("o", "#2ca02c", 8.0),
    "collision": ("X", "#e00000", 11.0),
    "abort": ("s", "#ff8c00", 8.0),
    "timeout": ("D", "#8a8a8a", 7.0),
}


def goal_color(name: str, index: int = 0) -> str:
    """The colour of goal ``name`` (the paper's goals have fixed colours; others cycle by ``index``)."""
    return GOAL_COLORS.get(name, _CYCLE[index % len(_CYCLE)])
