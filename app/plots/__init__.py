"""Figures (matplotlib, Agg canvas, no pyplot): world top views and trajectory overlays."""

from __future__ import annotations

from app.plots.palette import END_MARKERS, GOAL_COLORS, TrajectoryEnd, goal_color
from app.plots.world_view import Trajectory, draw_trajectories, draw_world, save_world_png, world_figure

__all__ = [
    "END_MARKERS",
    "GOAL_COLORS",
    "Trajectory",
    "TrajectoryEnd",
    "draw_trajectories",
    "draw_world",
    "goal_color",
    "save_world_png",
    "world_figure",
]
