"""Planning: cost-aware grid A* (global) and a Timed-Elastic-Band local planner with homotopy classes."""

from stack.planning.astar import (
    AStarConfig,
    AStarPlanner,
    GlobalPlan,
    astar_grid,
    path_blocked,
    resample_path,
    step_costs,
)
from stack.planning.costmaps import footprint_collides, inflated_costmap, relax_doubtful
from stack.planning.hysteresis import path_cost, path_valid, prune_path
from stack.planning.smoothing import segment_max_cost, smooth_path
from stack.planning.teb import Candidate, LocalPlan, TEBConfig, TEBPlanner

__all__ = [
    "AStarConfig",
    "AStarPlanner",
    "Candidate",
    "GlobalPlan",
    "LocalPlan",
    "TEBConfig",
    "TEBPlanner",
    "astar_grid",
    "footprint_collides",
    "inflated_costmap",
    "path_blocked",
    "path_cost",
    "path_valid",
    "prune_path",
    "relax_doubtful",
    "resample_path",
    "segment_max_cost",
    "smooth_path",
    "step_costs",
]
