"""Timed-Elastic-Band local planner (Rösmann et al.) with homotopy-class exploration."""

from stack.planning.local.base import LocalPlan
from stack.planning.teb.band import Band, band_from_path, resize_band, update_band
from stack.planning.teb.config import TEBConfig
from stack.planning.teb.homotopy import explore_paths, same_class, winding_signature
from stack.planning.teb.obstacles import ObstacleField, build_obstacle_field
from stack.planning.teb.optimizer import footprint_circles, optimize
from stack.planning.teb.planner import Candidate, TEBPlanner, local_goal_and_vias

__all__ = [
    "Band",
    "Candidate",
    "LocalPlan",
    "ObstacleField",
    "TEBConfig",
    "TEBPlanner",
    "band_from_path",
    "build_obstacle_field",
    "explore_paths",
    "footprint_circles",
    "local_goal_and_vias",
    "optimize",
    "resize_band",
    "same_class",
    "update_band",
    "winding_signature",
]
