"""The standard pipeline: source -> perception -> mapping -> global / local planning -> command gate,
plus the mission manager."""

from __future__ import annotations

from typing import Any, Literal

from stack.config import StackConfig
from stack.runtime.stage import Stage
from stack.runtime.stages.command import CommandGate
from stack.runtime.stages.localization import LocalizationStage
from stack.runtime.stages.mapping import MappingStage
from stack.runtime.stages.mission import MissionStage
from stack.runtime.stages.perception import PerceptionStage
from stack.runtime.stages.planning import GlobalPlannerStage, LocalPlannerStage
from stack.runtime.stages.source import SimSensors, SimSource


def build_stages(
    config: StackConfig,
    *,
    world: Any = "easy",
    seed: int = 0,
    sim_config: Any = None,
    depth_model: Any = None,
    sensors: Literal["auto", "both", "lidar", "camera"] = "auto",
    ros2: Any = None,
) -> list[Stage]:
    """Fresh stage objects for one run (``world``: a name, a path or a ``World``). Order matters only for
    ties in the stepped runner: upstream stages first. ``sensors="auto"`` renders only what the active
    perception mode reads (``runner.render_inactive_sensor`` renders both). ``config.source.kind`` picks the
    source: the simulator (``world``, ``seed``, ``sim_config``, ``sensors``) or a recording (``replay``, read
    with the robot file ``config.source.robot``, the simulator's robot by default) or a live ROS 2 robot
    (``ros2``, the source's ``Ros2Binding`` or a factory of one; default a participant on the robot file's
    ``dds`` configuration)."""
    if config.source.kind == "ros2":
        from stack.core.robot_file import load_robot_file
        from stack.runtime.stages.ros2_source import Ros2Source

        sources = [Ros2Source(config, load_robot_file(config.source.robot), binding=ros2)]
    elif config.source.kind == "replay":
        from stack.core.robot_file import SIM_ROBOT_FILE, load_robot_file
        from stack.runtime.stages.replay_source import ReplaySource

        sources: list[Stage] = [ReplaySource(config, load_robot_file(config.source.robot or SIM_ROBOT_FILE))]
    else:
        source = SimSource(config, world, seed=seed, sim_config=sim_config, sensors="none")
        sources = [source, SimSensors(config, source, sensors=sensors)]
    return [
        *sources,
        LocalizationStage(config),
        PerceptionStage(config, depth_model=depth_model, seed=seed),
        MappingStage(config),
        MissionStage(config),
        GlobalPlannerStage(config),
        LocalPlannerStage(config),
        CommandGate(config),
    ]
