"""Small fake stages for the console tests: a robot that follows the gated command and a mapper that
publishes a fixed costmap (the real stages have their own tests)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from stack.config import StackConfig
from stack.core import Costmap, PointCloud, Pose3D, RobotState, VelocityCommand
from stack.runtime import CommandGate, Inputs, LocalPlanSnapshot, MapSnapshot, MissionStage, ResetStage, Stage


class FakeSource(Stage):
    """Unicycle robot integrating the gate's command; publishes ``state`` and a ``cloud`` marker."""

    name = "source"
    inputs = ("cmd",)
    outputs = ("state", "cloud")

    def __init__(self, config: StackConfig):
        super().__init__(config)
        self.x = self.y = self.yaw = 0.0
        self.v = 0.0
        self.t_last: float | None = None
        self.resets: list[Any] = []

    def rate_hz(self) -> float:
        return 50.0

    def on_reset(self, command: ResetStage) -> None:
        self.resets.append(command)
        self.x = self.y = self.yaw = 0.0

    def step(self, inputs: Inputs, t: float) -> dict[str, Any]:
        cmd = inputs["cmd"]
        dt = 0.0 if self.t_last is None else t - self.t_last
        self.t_last = t
        v = w = 0.0
        if cmd is not None and inputs.age("cmd") <= self.config.safety.cmd_timeout_s:
            v, w = cmd.v, cmd.omega
        self.v = v
        self.yaw += w * dt
        self.x += v * np.cos(self.yaw) * dt
        self.y += v * np.sin(self.yaw) * dt
        state = RobotState(t, Pose3D(self.x, self.y, 0.46, 0.0, 0.0, self.yaw), v=v, omega=w)
        cloud = PointCloud(t, "odom", np.zeros((3, 3), np.float32))
        return {"state": state, "cloud": cloud}


@dataclass(frozen=True)
class FakeMappingOutput:
    local: Costmap
    global_: Costmap
    points: np.ndarray
    ground_mask: np.ndarray
    cloth: object = None  # no cloth: the viewer colours points by the ground mask

    @property
    def ground_height(self) -> np.ndarray:
        """Flat ground at z = 0 under the whole local map (the fake robot drives on a plane)."""
        return np.zeros(self.local.data.shape)

    @property
    def obstacle_height(self) -> np.ndarray:
        return np.where(self.local.data >= 253, 1.0, 0.0)


class FakeMapper(Stage):
    """A 40 x 30 costmap with a lethal block; records the CSF rigidness it mapped with."""

    name = "mapping"
    inputs = ("state",)
    outputs = ("map",)

    def rate_hz(self) -> float:
        return 10.0

    def step(self, inputs: Inputs, t: float) -> dict[str, Any]:
        data = np.zeros((30, 40), np.uint8)
        data[10:14, 20:25] = 254
        data[0, :] = 255
        cm = Costmap(t, "odom", data, 0.5, (-10.0, -7.5))
        out = FakeMappingOutput(cm, cm, np.zeros((4, 3), np.float32), np.ones(4, bool))
        params = {"ground.csf.rigidness": _get(self.config, "ground.csf.rigidness")}
        return {"map": MapSnapshot(t, out, params, self.config_version)}


@dataclass(frozen=True)
class _Plan:
    cmd: VelocityCommand
    trajectory: np.ndarray
    status: str = "ok"
    candidates: tuple = ()


class FakePlanner(Stage):
    """Drives straight at the goal at 1 m/s (a stand-in for A* + TEB)."""

    name = "local_planner"
    inputs = ("state", "goal")
    outputs = ("local_plan", "global_plan")

    def rate_hz(self) -> float:
        return 12.0

    def step(self, inputs: Inputs, t: float) -> dict[str, Any] | None:
        goal, state = inputs["goal"], inputs["state"]
        if goal is None or goal.state != "active" or state is None:
            return None
        p = state.pose
        heading = np.arctan2(goal.y - p.y, goal.x - p.x)
        err = (heading - p.yaw + np.pi) % (2 * np.pi) - np.pi
        band = np.array([[p.x, p.y, p.yaw], [goal.x, goal.y, heading]])
        cmd = VelocityCommand(t, 1.0 if abs(err) < 0.5 else 0.0, float(np.clip(2 * err, -1, 1)))
        return {"local_plan": LocalPlanSnapshot(t, goal.id, _Plan(cmd, band))}


def _get(config: StackConfig, key: str) -> Any:
    from stack.config import get_param

    try:
        return get_param(config, key)
    except Exception:  # noqa: BLE001 - the stand-in CSF config may lack the key
        return None


def fake_stages(config: StackConfig) -> list[Stage]:
    return [
        FakeSource(config),
        FakeMapper(config),
        MissionStage(config),
        FakePlanner(config),
        CommandGate(config),
    ]
