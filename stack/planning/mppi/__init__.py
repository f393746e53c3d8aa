"""Model Predictive Path Integral local planner (sampling-based MPC in the manner of Nav2's default
controller), beside TEB."""

from stack.planning.mppi.config import MPPIConfig
from stack.planning.mppi.cost_critic import (
    CostScore,
    Inflation,
    circumscribed_cost,
    covering_circles,
    footprint_outline,
    inflation_cost_at,
    score_costmap,
)
from stack.planning.mppi.dynamics import KinematicLimits, Rollouts, rollout
from stack.planning.mppi.planner import MPPIPlanner, rectangle_footprint
from stack.planning.mppi.update import savitzky_golay, softmax_weights, weighted_update

__all__ = [
    "CostScore",
    "Inflation",
    "KinematicLimits",
    "MPPIConfig",
    "MPPIPlanner",
    "Rollouts",
    "circumscribed_cost",
    "covering_circles",
    "footprint_outline",
    "inflation_cost_at",
    "rectangle_footprint",
    "rollout",
    "savitzky_golay",
    "score_costmap",
    "softmax_weights",
    "weighted_update",
]
