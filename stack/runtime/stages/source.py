"""The simulator as the pipeline's source: physics at ``runner.physics_hz``, LiDAR and camera at their rates.

The source integrates the simulator up to the runner's clock on every tick (sub-steps of at most one
physics period), so it works unchanged under the stepped runner (exact ticks) and the threaded runner
(wall-clock ticks that may arrive late). It applies the command gate's velocity only while it is fresh.
"""

from __future__ import annotations

import logging
from dataclasses import replace
from typing import Any, Literal

from stack.config import StackConfig
from stack.core import VelocityCommand
from stack.runtime.stage import Inputs, ResetStage, Stage

log = logging.getLogger(__name__)

#: Longest stretch (s) integrated in one tick: a source that fell far behind jumps instead of spiralling.
MAX_CATCH_UP_S = 0.5


def _load_world(world: Any):
    if isinstance(world, str | bytes) or hasattr(world, "__fspath__"):
        from stack.worlds import load_world

        return load_world(world)
    return world


def _next_due(due: float, period: float, t: float) -> float:
    """The next sensor time on the fixed grid ``due + k * period``; a late sensor skips, never bursts."""
    due += period
    return due if due > t + 1e-9 else t + period


def _sim_sensors(config: StackConfig, seed: int) -> Any:
    from stack.sim.sensors import SimSensorsConfig, SimulatedSensors

    noise = config.localization.sim_sensors.model_dump()
    return SimulatedSensors(SimSensorsConfig(**noise), seed=seed)


class SimSource(Stage):
    """Publishes ``truth_state`` (the simulator's ground truth, every tick; the localization stage turns it
    or the measurements into ``state``), the noisy ``imu`` / ``odom`` / ``gnss`` measurements
    (``stack.localization.measurements``, at their rates, from ``stack.sim.sensors`` with
    ``localization.sim_sensors``' noise), ``scan`` and ``frame`` (at the sensor rates), ``collision`` and
    ``world`` (once per reset). ``sensors="auto"`` renders only what the active perception mode reads."""

    name = "source"
    inputs = ("cmd",)
    outputs = ("truth_state", "imu", "odom", "gnss", "scan", "frame", "collision", "world")

    def __init__(
        self,
        config: StackConfig,
        world: Any,
        *,
        seed: int = 0,
        sim_config: Any = None,
        sensors: Literal["auto", "both", "lidar", "camera", "none"] = "auto",
    ):
        """``sensors="none"`` leaves rendering to a :class:`SimSensors` stage (its own thread)."""
        super().__init__(config)
        self.world_ref = world
        self.seed = seed
        self.sim_config = sim_config
        self.sensors = sensors
        self.sim = None
        self.measurements = None
        self.world = None
        self._offset = 0.0
        self._next_scan = 0.0
        self._next_frame = 0.0
        self._announce = True
        self._reported_collision = False

    def rate_hz(self) -> float:
        return self.config.runner.physics_hz

    def setup(self) -> None:
        from stack.sim import Simulator

        self.world = _load_world(self.world_ref)
        self.sim = Simulator(self.world, self.sim_config, seed=self.seed, robot=self.config.robot)
        self.measurements = _sim_sensors(self.config, self.seed)
        self._offset = self.now
        self._next_scan = self._next_frame = self.now
        self._announce = True
        self._reported_collision = False

    def reset(self) -> None:
        """A restart after a failure keeps the robot where it is (only a ResetStage reloads the world)."""
        if self.sim is None:
            self.setup()

    def on_reset(self, command: ResetStage) -> None:
        if command.world is not None:
            self.world_ref = command.world
        if command.seed is not None:
            self.seed = command.seed
        self.setup()

    def _wants(self, sensor: Literal["lidar", "camera"]) -> bool:
        if self.sensors in ("both", sensor):
            return True
        if self.sensors != "auto":
            return False
        if self.config.runner.render_inactive_sensor:
            return True
        return (self.config.perception.mode == "lidar") == (sensor == "lidar")

    def step(self, inputs: Inputs, t: float) -> dict[str, Any]:
        sim = self.sim
        out: dict[str, Any] = {}
        if self._announce:
            out["world"] = self.world
            self._announce = False
        cmd: VelocityCommand | None = inputs["cmd"]
        v = omega = 0.0
        if cmd is not None and inputs.age("cmd") <= self.config.safety.cmd_timeout_s:
            v, omega = float(cmd.v), float(cmd.omega)
        target = t - self._offset
        if target - sim.t > MAX_CATCH_UP_S:
            log.debug("source %.3f s behind: skipping ahead", target - sim.t)
            sim.step(v, omega, MAX_CATCH_UP_S)
            self._offset = t - sim.t
        else:
            period = 1.0 / self.config.runner.physics_hz
            while target - sim.t > 1e-9:
                sim.step(v, omega, min(period, target - sim.t))
        out["truth_state"] = truth = replace(sim.state, t=t)
        out.update(self.measurements.observe(truth))
        if sim.collision is not None and not self._reported_collision:
            out["collision"] = sim.collision
            self._reported_collision = True
        out.update(self.render(t))
        return out

    def reset_schedule(self, t: float) -> None:
        """Make both sensors due at ``t``."""
        self._next_scan = self._next_frame = t

    def wants(self, sensor: Literal["lidar", "camera"]) -> bool:
        """Whether ``sensor`` is rendered under the current config."""
        return self._wants(sensor)

    def render(self, t: float) -> dict[str, Any]:
        """The sensor outputs due at ``t`` (LiDAR scan, camera frame), stamped ``t``."""
        sim = self.sim
        out: dict[str, Any] = {}
        if sim is None:
            return out
        if t >= self._next_scan - 1e-9 and self._wants("lidar"):
            out["scan"] = replace(sim.lidar_scan(), t=t)
            self._next_scan = _next_due(self._next_scan, 1.0 / self.config.runner.lidar_hz, t)
        if t >= self._next_frame - 1e-9 and self._wants("camera"):
            out["frame"] = replace(sim.camera_frame(), t=t)
            self._next_frame = _next_due(self._next_frame, 1.0 / self.config.runner.camera_hz, t)
        return out

    def info(self) -> dict[str, Any]:
        return {"world": None if self.world is None else self.world.name, "seed": self.seed}


class SimSensors(Stage):
    """Renders the simulator's LiDAR and camera in their own stage (thread), so physics and the robot
    state keep their rate while a 640 x 360 frame or a 65 k-ray sweep is being cast.

    Reads the source's simulator (rendering only reads the current pose, which the physics replaces
    atomically, and the sensor RNG, which physics never uses). In the stepped runner it ticks after the
    source at equal times, so it renders the pose of that instant.
    """

    name = "sensors"
    inputs = ("truth_state",)
    outputs = ("scan", "frame")

    def __init__(
        self,
        config: StackConfig,
        source: SimSource,
        *,
        sensors: Literal["auto", "both", "lidar", "camera"] = "auto",
    ):
        super().__init__(config)
        self.source = source
        self.renderer = SimSource(
            config, None, sensors=sensors
        )  # holds the schedule; its sim is the source's

    def rate_hz(self) -> float:
        return max(self.config.runner.lidar_hz, self.config.runner.camera_hz)

    def configure(self, old: StackConfig, new: StackConfig) -> None:
        self.renderer.config = new

    def on_reset(self, command: ResetStage) -> None:
        self.renderer.reset_schedule(self.now)

    def reset(self) -> None:
        """Nothing to rebuild: the simulator belongs to the source."""

    def step(self, inputs: Inputs, t: float) -> dict[str, Any] | None:
        self.renderer.sim = self.source.sim
        return self.renderer.render(t) or None

    def info(self) -> dict[str, Any]:
        r = self.renderer
        return {"lidar": r.wants("lidar"), "camera": r.wants("camera")}
