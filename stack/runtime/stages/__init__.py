"""The pipeline's concrete stages."""

from stack.runtime.stages.command import CommandGate
from stack.runtime.stages.mapping import MappingStage
from stack.runtime.stages.mission import MissionStage
from stack.runtime.stages.perception import PerceptionStage, depth_model_label
from stack.runtime.stages.planning import GlobalPlannerStage, LocalPlannerStage
from stack.runtime.stages.source import SimSensors, SimSource

__all__ = [
    "CommandGate",
    "GlobalPlannerStage",
    "LocalPlannerStage",
    "MappingStage",
    "MissionStage",
    "PerceptionStage",
    "SimSensors",
    "SimSource",
    "depth_model_label",
]
