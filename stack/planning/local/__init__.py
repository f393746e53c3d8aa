"""The local planner interface: one :class:`LocalPlan` every planner returns, the :class:`LocalPlanner`
protocol, the registry ``planning.local.kind`` selects from, the one :class:`GoalChecker` the planner stage
and the mission manager share, and the recoveries and tight-spot manoeuvres applied around any planner."""

from stack.planning.local.base import (
    MAKING_PROGRESS,
    FailureReason,
    InflationLaw,
    LocalPlan,
    LocalPlanner,
    LocalPlanStatus,
    RecoveryStage,
)
from stack.planning.local.config import LocalPlannerConfig, ManoeuvreConfig, RecoveryConfig
from stack.planning.local.goal_checker import GoalChecker, goal_checker, goal_reached_plan
from stack.planning.local.manoeuvres import (
    Manoeuvre,
    ManoeuvreRunner,
    choose_manoeuvre,
    reverse_arc,
    rotation_clear,
)
from stack.planning.local.recoveries import (
    OscillationDetector,
    RecoveringPlanner,
    RecoverySequence,
    backup_command,
    path_ahead,
    rotate_command,
)
from stack.planning.local.registry import (
    build_local_planner,
    inflation_law,
    local_planner_kinds,
    planner_config,
    planner_entry,
    register_local_planner,
    unregister_local_planner,
)

__all__ = [
    "MAKING_PROGRESS",
    "FailureReason",
    "GoalChecker",
    "InflationLaw",
    "LocalPlan",
    "LocalPlanStatus",
    "LocalPlanner",
    "LocalPlannerConfig",
    "Manoeuvre",
    "ManoeuvreConfig",
    "ManoeuvreRunner",
    "OscillationDetector",
    "RecoveringPlanner",
    "RecoveryConfig",
    "RecoveryStage",
    "RecoverySequence",
    "backup_command",
    "build_local_planner",
    "choose_manoeuvre",
    "goal_checker",
    "goal_reached_plan",
    "inflation_law",
    "local_planner_kinds",
    "path_ahead",
    "planner_config",
    "planner_entry",
    "register_local_planner",
    "reverse_arc",
    "rotate_command",
    "rotation_clear",
    "unregister_local_planner",
]
