"""The stage framework and the two runners that schedule the same stages.

``SteppedRunner`` (simulated time, deterministic: benchmarks and tests) and ``ThreadedRunner`` (one
thread per stage, wall clock: the service)."""

from stack.runtime.build import build_stages
from stack.runtime.drive import Arm, Disarm, DriveStatus, arming_required, deadman_timeout
from stack.runtime.goal_validation import GoalRejected, MapExtent
from stack.runtime.mailbox import Bus, Mailbox, Sample
from stack.runtime.mission import (
    CancelGoal,
    CancelMission,
    MissionManager,
    SetGoal,
    StartMission,
)
from stack.runtime.navstack import NavStack, plain
from stack.runtime.observer import RunnerObserver
from stack.runtime.snapshots import (
    GlobalPlanSnapshot,
    GoalState,
    GoalStatus,
    LocalizationHealth,
    LocalPlanSnapshot,
    MapSnapshot,
    MissionStatus,
)
from stack.runtime.stage import Inputs, ResetStage, SetConfig, Stage
from stack.runtime.stages import (
    CommandGate,
    GlobalPlannerStage,
    LocalPlannerStage,
    MappingStage,
    MissionStage,
    PerceptionStage,
    SimSensors,
    SimSource,
)
from stack.runtime.stats import HealthSnapshot, StageHealth, StageMeter
from stack.runtime.stepped import RunResult, SteppedRunner
from stack.runtime.threaded import ThreadedRunner

__all__ = [
    "Arm",
    "Bus",
    "CancelGoal",
    "CancelMission",
    "CommandGate",
    "Disarm",
    "DriveStatus",
    "GlobalPlanSnapshot",
    "GlobalPlannerStage",
    "GoalRejected",
    "GoalState",
    "GoalStatus",
    "HealthSnapshot",
    "Inputs",
    "LocalizationHealth",
    "LocalPlanSnapshot",
    "LocalPlannerStage",
    "Mailbox",
    "MapExtent",
    "MapSnapshot",
    "MappingStage",
    "MissionManager",
    "MissionStage",
    "MissionStatus",
    "PerceptionStage",
    "ResetStage",
    "RunResult",
    "RunnerObserver",
    "Sample",
    "SetConfig",
    "SetGoal",
    "SimSensors",
    "SimSource",
    "Stage",
    "StageHealth",
    "StageMeter",
    "StartMission",
    "SteppedRunner",
    "ThreadedRunner",
    "NavStack",
    "plain",
    "arming_required",
    "build_stages",
    "deadman_timeout",
]
