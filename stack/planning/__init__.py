"""Planning: cost-aware grid A* (global), the local planner interface (:mod:`stack.planning.local`) and its
planners: Timed-Elastic-Band with homotopy classes, MPPI."""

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
from stack.planning.local import GoalChecker, LocalPlan, LocalPlanner, LocalPlannerConfig
from stack.planning.mppi import MPPIConfig, MPPIPlanner
from stack.planning.path_smoothing import segment_max_cost, smooth_path
from stack.planning.teb import Candidate, TEBConfig, TEBPlanner

__all__ = [
    "AStarConfig",
    "AStarPlanner",
    "Candidate",
    "GlobalPlan",
    "GoalChecker",
    "LocalPlan",
    "LocalPlanner",
    "LocalPlannerConfig",
    "MPPIConfig",
    "MPPIPlanner",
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
