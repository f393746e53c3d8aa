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
from stack.planning.smoothing import segment_max_cost, smooth_path

__all__ = [
    "AStarConfig",
    "AStarPlanner",
    "GlobalPlan",
    "astar_grid",
    "path_blocked",
    "resample_path",
    "segment_max_cost",
    "smooth_path",
    "step_costs",
]
