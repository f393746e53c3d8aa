"""Planning: cost-aware grid A* (global); local planners: Timed-Elastic-Band with homotopy classes, MPPI."""

from stack.planning.astar import (
    AStarConfig,
    AStarPlanner,
    GlobalPlan,
    astar_grid,
    astar_grid_python,
    path_blocked,
    resample_path,
    step_costs,
)
from stack.planning.costmaps import footprint_collides, footprint_samples, inflated_costmap, relax_doubtful
from stack.planning.hysteresis import path_cost, path_valid, prune_path
from stack.planning.mppi import MPPIConfig, MPPIPlanner
from stack.planning.smoothing import segment_max_cost, smooth_path
from stack.planning.teb import Candidate, LocalPlan, TEBConfig, TEBPlanner

__all__ = [
    "AStarConfig",
    "AStarPlanner",
    "Candidate",
    "GlobalPlan",
    "LocalPlan",
    "MPPIConfig",
    "MPPIPlanner",
    "TEBConfig",
    "TEBPlanner",
    "astar_grid",
    "astar_grid_python",
    "footprint_collides",
    "footprint_samples",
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
