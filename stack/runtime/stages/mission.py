"""The goal / mission stage: publishes the current ``GoalStatus`` on ``goal`` and every mission on
``missions``."""

from __future__ import annotations

from typing import Any

from stack.config import StackConfig
from stack.planning.local import goal_checker
from stack.runtime.mission import CancelGoal, CancelMission, MissionManager, SetGoal, StartMission
from stack.runtime.stage import Inputs, ResetStage, Stage


class MissionStage(Stage):
    """Schedules the :class:`MissionManager` and publishes ``goal`` and ``missions``."""

    name = "mission"
    inputs = ("state", "map_state", "global_plan", "local_plan", "collision")
    outputs = ("goal", "missions")

    def __init__(self, config: StackConfig):
        super().__init__(config)
        self.manager = self._new_manager()
        self._dirty = True

    def _new_manager(self) -> MissionManager:
        return MissionManager(self.config.safety, goal_checker(self.config.planning.local))

    def rate_hz(self) -> float:
        return self.config.runner.mission_hz

    def configure(self, old: StackConfig, new: StackConfig) -> None:
        self.manager.safety = new.safety
        self.manager.goal_checker = goal_checker(new.planning.local)

    def on_reset(self, command: ResetStage) -> None:
        self.manager.cancel(self.now, "simulation reset")
        self._dirty = True

    def reset(self) -> None:
        """A restart keeps the goals (the manager holds no derived state worth dropping)."""

    def handle(self, command: Any) -> None:
        t = self.now
        if isinstance(command, SetGoal):
            self.manager.set_goal(command, t)
        elif isinstance(command, CancelGoal):
            self.manager.cancel(t, command.reason)
        elif isinstance(command, StartMission):
            self.manager.start_mission(command, t)
        elif isinstance(command, CancelMission):
            self.manager.cancel_mission(command.mission_id, t)
        else:
            super().handle(command)
            return
        self._dirty = True

    def step(self, inputs: Inputs, t: float) -> dict[str, Any] | None:
        before = self.manager.goal
        state = inputs["state"]
        if before is not None and before.frame == "map" and inputs["map_state"] is not None:
            state = inputs["map_state"]  # a map goal is judged on the map-frame estimate
        goal = self.manager.update(t, state, inputs["global_plan"], inputs["local_plan"], inputs["collision"])
        out: dict[str, Any] = {}
        if goal is not None and (goal is not before or self._dirty or goal.state == "active"):
            out["goal"] = goal
        if self._dirty or (goal is not before):
            out["missions"] = dict(self.manager.missions)
        self._dirty = False
        return out or None
