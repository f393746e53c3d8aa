"""``NavStack``: the running stack behind one small command surface (REST, viewer and tests use it).

Every method only validates and enqueues commands for the owning stages (or reads mailboxes); nothing
here computes or blocks on a stage. Config changes go through :func:`stack.config.apply_params`, so the
REST API, the viewer's sliders and presets share one validation path.
"""

from __future__ import annotations

import itertools
import logging
import math
import secrets
import threading
from collections.abc import Callable, Sequence
from dataclasses import asdict, is_dataclass, replace
from pathlib import Path
from typing import Any, Literal

from stack.config import StackConfig, apply_params, get_param, load_preset
from stack.core import VelocityCommand
from stack.runtime.build import build_stages
from stack.runtime.drive import Arm, Disarm, DriveStatus, arming_required, deadman_timeout
from stack.runtime.goal_validation import GoalRejected, MapExtent, check_goal, check_waypoints
from stack.runtime.mission import CancelGoal, CancelMission, SetGoal, StartMission
from stack.runtime.overload import overload
from stack.runtime.snapshots import GoalStatus, MissionStatus
from stack.runtime.stage import ResetStage, SetConfig, Stage
from stack.runtime.stepped import SteppedRunner
from stack.runtime.threaded import ThreadedRunner

log = logging.getLogger(__name__)

#: Inputs whose age ``status()`` reports, with the safety timeout that applies to each.
_WATCHED = {
    "state": "state_timeout_s",
    "cloud": "perception_timeout_s",
    "local_plan": "cmd_timeout_s",
    "map": "map_timeout_s",
}

#: The keys :meth:`NavStack.status` always has (an added section may not take one).
_STATUS_KEYS = frozenset(
    {"t", "world", "seed", "mode", "preset", "config_version", "depth_model", "stages", "robot", "command"}
    | {"goal", "inputs", "health", "collision", "drive", "service"}
)


def plain(obj: Any) -> Any:
    """A dataclass / numpy-free copy of ``obj`` for JSON (arrays become lists)."""
    import numpy as np

    if is_dataclass(obj) and not isinstance(obj, type):
        return {k: plain(v) for k, v in asdict(obj).items()}
    if isinstance(obj, dict):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and math.isnan(obj):  # NaN is not JSON
        return None
    return obj


class NavStack:
    """The stack's stages under a runner, plus the operator's command surface.

    ``runner="threaded"`` for the service (``start()`` / ``stop()``), ``"stepped"`` for deterministic use
    (advance with ``self.runner.run_for(dt)``). ``stages`` replaces the standard pipeline (tests).
    """

    def __init__(
        self,
        config: StackConfig,
        *,
        world: Any = "easy",
        seed: int = 0,
        runner: Literal["threaded", "stepped"] = "threaded",
        sim_config: Any = None,
        stages: Sequence[Stage] | None = None,
    ):
        self._lock = threading.Lock()  # guards config / version / pending, never held while a stage runs
        self._config = config
        self._version = 0
        self.world_name = world if isinstance(world, str) else getattr(world, "name", str(world))
        self.seed = seed
        if stages is None:
            stages = build_stages(config, world=world, seed=seed, sim_config=sim_config)
        self.stages = list(stages)
        kind = ThreadedRunner if runner == "threaded" else SteppedRunner
        self.runner: ThreadedRunner | SteppedRunner = kind(self.stages, config)
        self.bus = self.runner.bus
        self._ids = itertools.count(1)
        self._pending_goal: GoalStatus | None = None
        self._pending_missions: dict[str, MissionStatus] = {}
        self._config_listeners: list[Callable[[StackConfig], None]] = []
        self._status_sections: dict[str, Callable[[], dict[str, Any]]] = {}

    # -- lifecycle --------------------------------------------------------------------------------
    def start(self, *, timeout: float = 60.0) -> None:
        if isinstance(self.runner, ThreadedRunner):
            self.runner.start(timeout=timeout)

    def stop(self) -> None:
        if isinstance(self.runner, ThreadedRunner):
            self.runner.stop()

    def now(self) -> float:
        return self.runner.now() if isinstance(self.runner, ThreadedRunner) else self.runner.t

    def _has(self, name: str) -> bool:
        return any(s.name == name for s in self.stages)

    def _submit(self, name: str, command: Any) -> None:
        if self._has(name):
            self.runner.submit(name, command)

    def _new_id(self, prefix: str) -> str:
        return f"{prefix}{next(self._ids)}-{secrets.token_hex(3)}"

    # -- config -----------------------------------------------------------------------------------
    @property
    def config(self) -> StackConfig:
        return self._config

    @property
    def config_version(self) -> int:
        return self._version

    def _set_config(self, new: StackConfig) -> StackConfig:
        if new.source != self._config.source:  # a preset or restored state never switches the source
            from stack.runtime.stages.replay_source import keep_source

            new = keep_source(new, self._config.source)
        if new.safety.require_arm != self._config.safety.require_arm:  # nor whether arming is required
            safety = new.safety.model_copy(update={"require_arm": self._config.safety.require_arm})
            new = new.model_copy(update={"safety": safety})
        with self._lock:
            self._version += 1
            self._config = new
            version = self._version
        self.runner.config = new
        self.runner.broadcast(SetConfig(new, version))
        for listener in list(self._config_listeners):
            try:
                listener(new)
            except Exception:  # a listener (e.g. the state file) must not undo an accepted change
                log.exception("config listener %r failed", listener)
        return new

    def on_config_change(self, listener: Callable[[StackConfig], None]) -> None:
        """Call ``listener(config)`` after every accepted config change (params, mode, preset)."""
        self._config_listeners.append(listener)

    def use_config(self, config: StackConfig) -> StackConfig:
        """Replace the whole config (already validated: a restored state, a user preset)."""
        return self._set_config(config)

    def patch_params(self, params: dict[str, Any], *, strict: bool = False) -> StackConfig:
        """Validate and apply dotted-key params, all or nothing (``ParamError`` names the key);
        ``strict``: JSON values, no coercion (REST)."""
        with self._lock:
            new = apply_params(self._config, params, strict=strict)
        return self._set_config(new)

    def param(self, key: str) -> Any:
        return get_param(self._config, key)

    def use_preset(self, name: str | Path) -> StackConfig:
        """Load a preset (with this world's overrides), keeping the current perception mode."""
        new = load_preset(name, world=self.world_name, mode=self._config.perception.mode)
        return self._set_config(new)

    @property
    def depth_model(self) -> str:
        """The active depth model (as the perception stage reports it, else the config's choice)."""
        for st in self.stages:
            if st.name == "perception":
                return str(st.info().get("depth_model"))
        return str(self._config.perception.mono.depth_model)

    @property
    def mode(self) -> str:
        return self._config.perception.mode

    def set_mode(self, mode: Literal["lidar", "mono"]) -> StackConfig:
        """Switch perception; applied by the perception stage before its next cycle."""
        return self.patch_params({"perception.mode": mode})

    # -- goals and missions -----------------------------------------------------------------------
    def map_extent(self) -> MapExtent:
        """The global map's area: the newest global costmap's, else the square of
        ``mapping.costmap.global_length`` the mapping stage will build around the robot."""
        snap = self.bus.latest("map")
        global_ = getattr(getattr(snap, "output", None), "global_", None)
        if global_ is not None:
            return MapExtent.of_costmap(global_)
        state = self.bus.latest("state")
        center = (0.0, 0.0) if state is None else (float(state.pose.x), float(state.pose.y))
        return MapExtent.around(center, self._config.mapping.costmap.global_length)

    def set_goal(self, x: float, y: float, *, frame: str = "odom", tolerance: float | None = None) -> str:
        """Navigate to (x, y) in ``frame`` (map -> odom is the identity here); returns the goal id.

        ``GoalRejected`` (naming ``x`` or ``y``) when a coordinate is not finite or lies outside the global
        map by more than ``safety.goal_map_margin_m``; nothing is sent then."""
        x, y = check_goal(x, y, self.map_extent(), margin=self._config.safety.goal_map_margin_m)
        if tolerance is not None and not (math.isfinite(tolerance) and tolerance > 0):
            raise GoalRejected("tolerance", f"must be a positive finite number, got {tolerance}")
        gid = self._new_id("g")
        cmd = SetGoal(gid, x, y, frame, tolerance)
        tol = tolerance if tolerance is not None else self._config.planning.local.xy_goal_tolerance
        with self._lock:
            self._pending_goal = GoalStatus(gid, float(x), float(y), frame, tol, "active", self.now())
        self._submit("command", cmd)
        self._submit("mission", cmd)
        return gid

    def current_goal(self) -> GoalStatus | None:
        """The newest goal: the mission manager's view, or the just-submitted one it has not seen yet."""
        published: GoalStatus | None = self.bus.latest("goal")
        with self._lock:
            pending = self._pending_goal
        if pending is not None and (published is None or published.t_start < pending.t_start - 1e-9):
            return pending
        return published

    def cancel_goal(self, reason: str = "canceled by operator") -> GoalStatus | None:
        """Stop the robot now (command gate) and cancel the goal and its mission; returns the goal."""
        cmd = CancelGoal(reason)
        with self._lock:
            self._pending_goal = None
            self._pending_missions.clear()
        self._submit("command", cmd)
        self._submit("mission", cmd)
        return self.current_goal()

    def start_mission(
        self,
        waypoints: Sequence[tuple[float, float]],
        *,
        loop: bool = False,
        frame: str = "odom",
        tolerance: float | None = None,
    ) -> str:
        """Run ``waypoints`` in order (``loop``: start over after the last); returns the mission id.

        ``GoalRejected`` naming ``waypoints.<i>.x`` / ``.y`` as :meth:`set_goal` for any waypoint."""
        wps = check_waypoints(waypoints, self.map_extent(), margin=self._config.safety.goal_map_margin_m)
        if tolerance is not None and not (math.isfinite(tolerance) and tolerance > 0):
            raise GoalRejected("tolerance", f"must be a positive finite number, got {tolerance}")
        mid = self._new_id("m")
        with self._lock:
            self._pending_missions[mid] = MissionStatus(mid, wps, loop, "active")
            self._pending_goal = None
        self._submit("command", SetGoal(f"{mid}-0", *wps[0]))
        self._submit("mission", StartMission(mid, wps, loop, frame, tolerance))
        return mid

    def missions(self) -> dict[str, MissionStatus]:
        out = dict(self.bus.latest("missions") or {})
        with self._lock:
            for mid, m in list(self._pending_missions.items()):
                if mid in out:
                    del self._pending_missions[mid]
                else:
                    out[mid] = m
        return out

    def mission(self, mission_id: str) -> MissionStatus | None:
        return self.missions().get(mission_id)

    def cancel_mission(self, mission_id: str) -> bool:
        m = self.mission(mission_id)
        if m is None:
            return False
        if m.state == "active":
            self._submit("command", CancelGoal("mission canceled"))
            self._submit("mission", CancelMission(mission_id))
            with self._lock:
                if mission_id in self._pending_missions:  # not seen by the mission stage yet
                    self._pending_missions[mission_id] = replace(
                        m, state="canceled", reason="mission canceled"
                    )
        return True

    # -- arming, stop, deadman --------------------------------------------------------------------
    def arm(self) -> None:
        """Let the robot move (the gate applies it before its next tick; arming renews the deadman)."""
        self.heartbeat()
        self._submit("command", Arm())

    def stop_robot(self, reason: str = "operator_stop") -> None:
        """Zero the velocity now and disarm: a zero command goes on ``cmd`` at once (as the watchdog's
        does), and the gate, disarmed before its next tick, keeps it zero until the robot is armed again."""
        self._submit("command", Disarm(reason))
        now = self.now()
        self.runner.publish("cmd", VelocityCommand(now, 0.0, 0.0, "disarmed"), now)

    def heartbeat(self) -> None:
        """Renew the operator's deadman (cheap: one mailbox put)."""
        self.bus["heartbeat"].put(True, self.now())

    def drive_status(self) -> dict[str, Any]:
        """``required``, ``armed``, ``reason`` (why disarmed; None while armed) and ``heartbeat_age_s`` (s
        since the deadman was last renewed, by a heartbeat or the arm itself; None before either) with
        ``heartbeat_timeout_s`` (the deadman in force; None: none)."""
        drive: DriveStatus | None = self.bus.latest("drive")
        cfg = self._config
        if drive is None:  # the gate has not ticked yet: its initial state
            required = arming_required(cfg)
            drive = DriveStatus(0.0, required, not required, "not_armed" if required else None)
        hb = self.bus["heartbeat"].latest()
        renewed = max(-math.inf if hb is None else hb.stamp, drive.armed_t)
        age = None if math.isinf(renewed) else round(max(self.now() - renewed, 0.0), 3)
        return {
            "required": drive.required,
            "armed": drive.armed,
            "reason": drive.reason,
            "heartbeat_age_s": age,
            "heartbeat_timeout_s": deadman_timeout(cfg),
        }

    # -- simulation -------------------------------------------------------------------------------
    def reset_sim(self, world: str | None = None, seed: int | None = None) -> None:
        """Reload the world (validated here, ``WorldFileError`` if unknown) and reset every stage; a new
        world reloads the preset with that world's overrides (keeping the perception mode)."""
        loaded = None
        if world is not None:
            from stack.worlds import load_world

            loaded = load_world(world)
        if seed is not None:
            self.seed = seed
        with self._lock:
            self._pending_goal = None
            self._pending_missions.clear()
        self._submit("command", CancelGoal("simulation reset"))
        self._submit("mission", CancelGoal("simulation reset"))
        if loaded is not None and loaded.name != self.world_name:
            self.world_name = loaded.name
            try:
                self._set_config(load_preset(self._config.name, world=loaded.name, mode=self.mode))
            except FileNotFoundError:
                pass
        self.runner.broadcast(ResetStage(world=loaded, seed=seed))

    # -- observation ------------------------------------------------------------------------------
    def latest(self, name: str) -> Any:
        return self.bus.latest(name)

    def health(self) -> dict[str, Any]:
        """Why the robot may not move at full speed: ``failed`` / ``stalled`` / ``slow`` stage names (from
        the runner's health), the diverged ``localization`` reason (None when fine), ``speed_scale`` (the
        factor the command gate applies: 1, ``safety.slow_speed_scale`` while a stage is slow, 0 when a
        failed or stalled stage stops the robot) and ``stop_reason`` (the gate's latest zero-command reason,
        None while it drives)."""
        snap = self.bus.latest("health")
        failed = [] if snap is None else snap.failed()
        stalled = [] if snap is None else snap.stalled()
        slow = [] if snap is None else snap.slow()
        loc = self.bus.latest("localization")
        cmd = self.bus.latest("cmd")
        scale = 1.0
        if failed or stalled or (loc is not None and loc.diverged):
            scale = 0.0
        elif slow:
            scale = self._config.safety.slow_speed_scale
        stopped = cmd is not None and cmd.v == 0.0 and cmd.omega == 0.0 and bool(cmd.reason)
        return {
            "failed": failed,
            "stalled": stalled,
            "slow": slow,
            "localization": None if loc is None or not loc.diverged else (loc.reason or "diverged"),
            "speed_scale": scale,
            "stop_reason": cmd.reason if stopped else None,
        }

    def add_status_section(self, name: str, provider: Callable[[], dict[str, Any]]) -> None:
        """Show ``provider()`` under ``name`` in every :meth:`status` (what runs beside the stages, e.g. the
        ROS 2 outputs). ``provider`` must be cheap and thread-safe: every ``/status`` calls it."""
        if name in self._status_sections or name in _STATUS_KEYS:
            raise ValueError(f"status section {name!r} exists already")
        self._status_sections[name] = provider

    def status(self) -> dict[str, Any]:
        """Plain-data status: stages (measured Hz, latency, health), robot, command, goal, inputs, and the
        sections added with :meth:`add_status_section`."""
        now = self.now()
        cfg = self._config
        stages = self.runner.stats()
        state = self.bus.latest("state")
        cmd = self.bus.latest("cmd")
        inputs = {}
        sensor = "scan" if cfg.perception.mode == "lidar" else "frame"
        watched = dict(_WATCHED)
        watched[sensor] = "perception_timeout_s"
        for name, timeout_key in watched.items():
            sample = self.bus[name].latest()
            timeout = getattr(cfg.safety, timeout_key)
            age = None if sample is None else round(now - sample.stamp, 3)
            inputs[name] = {"age_s": age, "timeout_s": timeout, "stale": age is None or age > timeout}
        robot = None
        if state is not None:
            p = state.pose
            robot = {
                "t": state.t,
                "x": p.x,
                "y": p.y,
                "z": p.z,
                "yaw": p.yaw,
                "v": state.v,
                "omega": state.omega,
            }
        goal = self.current_goal()
        perception = stages.get("perception", {})
        health = self.health()
        health.update(overload(stages))
        collision = self.bus.latest("collision")
        return plain(
            {
                "t": round(now, 3),
                "world": self.world_name,
                "seed": self.seed,
                "mode": cfg.perception.mode,
                "preset": cfg.name,
                "config_version": self._version,
                "depth_model": perception.get("depth_model", cfg.perception.mono.depth_model),
                "stages": stages,
                "robot": robot,
                "command": None
                if cmd is None
                else {"t": cmd.t, "v": cmd.v, "omega": cmd.omega, "reason": cmd.reason},
                "goal": goal,
                "inputs": inputs,
                "health": health,
                "collision": collision,
                "drive": self.drive_status(),
                **{name: provider() for name, provider in self._status_sections.items()},
            }
        )
