"""The stack's outputs on ROS 2: the velocity command, costmaps, plans, goal and diagnostics.

:class:`Ros2Outputs` is a runner observer (``runner.add_observer``: it sees every value the stages publish
without touching a stage) with two threads of its own, so that publishing never runs on a stage's thread
and ``cmd_vel`` never waits behind the encoding of a costmap or a path:

- the command thread publishes ``cmd_vel`` at a fixed rate whatever the command stage does (a reliable,
  keep-last-1 writer, as ros2_control's reader expects), and falls to zero when the gate's command is late
  (a crashed or stalled command stage publishes nothing, so a publisher driven by its outputs would fall
  silent instead of stopping the robot). A gate command that changes what the robot is asked to do (a new
  velocity, a stop while it moves) wakes the thread and goes out at once; the fixed rate then resumes from
  it, so the repeats keep their period and the rate is never below ``cmd_rate_hz``.
- the map thread sleeps until the observer hook hands it a new costmap, plan or goal (a condition variable,
  no polling) or the diagnostics are due, and publishes it at once; costmaps are still published at most
  ``map_rate_hz`` (a map arriving sooner goes out when its slot opens, the newest one then).

Published (topic names from the robot file's ``ros2`` section, Nav2's names by default):

================================  =====================================  ===================================
``cmd_vel``                       Twist (or TwistStamped, base_link)     COMMAND, at ``cmd_rate_hz``
local / global costmap            OccupancyGrid (Nav2's cost mapping)    LATCHED, at most ``map_rate_hz``
global plan, local band           Path                                   RELIABLE, on change
goal                              PoseStamped                            LATCHED, on change
``/diagnostics``                  DiagnosticArray (rate, latency, state)  RELIABLE, ``diagnostics_rate_hz``
================================  =====================================  ===================================

Every command is clamped to the robot's velocity limits and its acceleration limits (a rising speed only:
a stop is published at once). The messages are built by the recorder's encoders
(:mod:`stack.recording.navigation`, rosbags classes) and copied field by field into the DDS types
(:func:`to_idl`), so a recording and the live topics carry the same values.

Optional goal input: a ``geometry_msgs/PoseStamped`` on ``goal_input_topic`` (off by default) goes to the
``goals`` callable given (``NavStack.set_goal``: the validation every REST goal passes); a refused goal is
logged and counted, never raised into DDS.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from types import SimpleNamespace
from typing import Any

import numpy as np

from stack.core import RobotModel, VelocityCommand
from stack.core.robot_file import RobotFile
from stack.recording.navigation import (
    encode_command,
    encode_costmap,
    encode_goal,
    encode_path,
    encode_stage_status,
)
from stack.recording.schemas import T, header
from stack.ros2.binding import Ros2Binding
from stack.ros2.clock import RobotClock
from stack.ros2.convert import to_idl
from stack.runtime.observer import RunnerObserver

log = logging.getLogger(__name__)

#: Seconds between two log lines of the same failing output.
FAILURE_LOG_INTERVAL_S = 10.0

#: Diagnostics values taken from a stage's runner summary (scalars; the stage's own info is left out).
DIAGNOSTIC_KEYS = ("state", "hz", "rate_hz", "latency_ms", "latency_p95_ms", "timing", "errors", "last_error")
#: Bus topics the outputs keep the newest value of.
OBSERVED_TOPICS = ("cmd", "map", "global_plan", "local_plan", "goal", "health")
#: Bus topics whose new value wakes the map thread (published as soon as it arrives).
NEWS_TOPICS = ("map", "global_plan", "local_plan", "goal")


def limit_acceleration(
    v: float, omega: float, prev: tuple[float, float], dt: float, robot: RobotModel
) -> tuple[float, float]:
    """(v, omega) with a rising magnitude limited to the robot's acceleration over ``dt`` from ``prev``;
    a falling magnitude (braking, a stop) passes unchanged, so a stop is never delayed."""

    def one(x: float, x0: float, a: float) -> float:
        if abs(x) <= abs(x0) and x * x0 >= 0.0:
            return x
        base = x0 if x * x0 > 0.0 else 0.0  # a sign change brakes to zero first (at once), then accelerates
        step = a * dt
        return float(np.clip(x, base - step, base + step))

    return one(v, prev[0], robot.max_acc_linear), one(omega, prev[1], robot.max_acc_angular)


class Ros2Outputs(RunnerObserver):
    """Publishes the stack's outputs on ROS 2 (see the module docstring); :meth:`start` / :meth:`stop`.

    ``stats``: the runner's per-stage summaries (``ThreadedRunner.stats``) for the diagnostics (default:
    the ``health`` topic's states); ``goals``: ``goals(x, y, frame)`` submits a goal (the goal input is
    subscribed only when the robot file enables it and this is given); ``goal_gate()``: None when a ROS goal
    may be accepted now, else the reason it is refused (e.g. the robot is not armed); ``runner_clock()``:
    the runner's time now (``ThreadedRunner.now``), which places a value's runner time on the monotonic
    clock exactly (without it, the offset is taken when a value arrives, late by its step's duration)."""

    def __init__(
        self,
        robot: RobotFile,
        *,
        binding: Ros2Binding | None = None,
        use_sim_time: bool | None = None,
        stats: Callable[[], dict[str, dict[str, Any]]] | None = None,
        goals: Callable[[float, float, str], Any] | None = None,
        goal_gate: Callable[[], str | None] | None = None,
        runner_clock: Callable[[], float] | None = None,
        monotonic: Callable[[], float] = time.monotonic,
    ) -> None:
        from stack.ros2.binding import ros2_binding

        self.robot = robot
        self.io = robot.ros2
        self.binding = binding or ros2_binding(robot.dds, "offroad_nav_outputs")
        self._own_binding = binding is None
        use_sim_time = robot.dds.use_sim_time if use_sim_time is None else use_sim_time
        self.clock = RobotClock(use_sim_time)
        self.stats = stats
        self.goals = goals
        self.goal_gate = goal_gate
        self.monotonic = monotonic  # the receive / publish clock (tests step it by hand)
        self.runner_clock = runner_clock
        self._lock = threading.Lock()
        self._latest: dict[str, tuple[Any, float]] = {}  # bus topic -> (value, monotonic time published)
        self._versions: dict[str, int] = {}  # bus topic -> values seen
        self._sent: dict[str, int] = {}  # bus topic -> version last published
        self._offset: float | None = None  # monotonic - runner time
        self._prev = (0.0, 0.0)
        self._target: tuple[float, float] = (0.0, 0.0)  # the (v, omega) the last cmd_vel was asked for
        self._last_tick: float | None = None
        self._last_map = -np.inf
        self._last_diag = -np.inf
        self._goal_key: tuple | None = None
        self.published: dict[str, int] = {}
        self.failures: dict[str, int] = {}
        self._failure_logged: dict[str, float] = {}
        self.goal_inputs = {"accepted": 0, "rejected": 0, "last_rejection": None}
        self.last_cmd = VelocityCommand(0.0, 0.0, 0.0, "not started")
        self._stop = threading.Event()
        self._cmd_wake = threading.Event()  # set by a changed gate command, and by stop()
        self._news = threading.Condition(self._lock)  # notified by a new map / plan / goal, and by stop()
        self._threads: list[threading.Thread] = []
        self._pubs = self._publishers()
        if use_sim_time:
            self.binding.node.subscribe(
                "/clock",
                self.binding.types["rosgraph_msgs/msg/Clock"],
                self.binding.qos.SENSOR,
                self.clock.on_clock,
            )
        if self.io.goal_input and goals is not None:
            self.binding.node.subscribe(
                self.io.goal_input_topic,
                self.binding.types["geometry_msgs/msg/PoseStamped"],
                self.binding.qos.RELIABLE,
                self._on_goal,
            )

    def _publishers(self) -> dict[str, Any]:
        io, ty, q, node = self.io, self.binding.types, self.binding.qos, self.binding.node
        twist = "geometry_msgs/msg/TwistStamped" if io.cmd_vel_stamped else "geometry_msgs/msg/Twist"
        grid, path = ty["nav_msgs/msg/OccupancyGrid"], ty["nav_msgs/msg/Path"]
        return {
            "cmd": node.publisher(io.cmd_vel_topic, ty[twist], q.COMMAND),
            "local_costmap": node.publisher(io.local_costmap_topic, grid, q.LATCHED),
            "global_costmap": node.publisher(io.global_costmap_topic, grid, q.LATCHED),
            "global_plan": node.publisher(io.global_plan_topic, path, q.RELIABLE),
            "local_plan": node.publisher(io.local_plan_topic, path, q.RELIABLE),
            "goal": node.publisher(io.goal_topic, ty["geometry_msgs/msg/PoseStamped"], q.LATCHED),
            "diagnostics": node.publisher(
                io.diagnostics_topic, ty["diagnostic_msgs/msg/DiagnosticArray"], q.RELIABLE
            ),
        }

    # -- observer ---------------------------------------------------------------------------------
    def on_publish(self, topic: str, value: Any, t: float) -> None:
        """Keep the newest value of an output topic; wake the thread that publishes it when it is news."""
        if topic not in OBSERVED_TOPICS or value is None:
            return
        mono = self.monotonic()
        with self._lock:
            self._latest[topic] = (value, mono)
            self._versions[topic] = self._versions.get(topic, 0) + 1
            self._offset = mono - t
            if topic in NEWS_TOPICS:
                self._news.notify()
        if topic == "cmd" and (value.v, value.omega) != self._target:
            self._cmd_wake.set()  # a new velocity or a stop goes out now, not on the next period

    def _take(self, topic: str) -> tuple[Any, float] | None:
        with self._lock:
            return self._latest.get(topic)

    def robot_time(self, t: float) -> float:
        """Header stamp (robot clock, s) of a value the runner published at runner time ``t``."""
        offset = self._offset if self.runner_clock is None else self.monotonic() - self.runner_clock()
        stamp = self.clock.at(t + offset) if offset is not None else self.clock.now()
        return max(0.0, stamp) if stamp is not None else 0.0

    # -- publishing -------------------------------------------------------------------------------
    def _publish(self, name: str, rosbags_msg: Any) -> None:
        self._pubs[name].publish(to_idl(rosbags_msg, self.binding.types))
        self.published[name] = self.published.get(name, 0) + 1

    def command(self, now: float) -> VelocityCommand:
        """The command to publish at monotonic ``now``: the gate's newest, zero when there is none or it is
        older than ``cmd_timeout_s``, clamped to the robot's velocity and acceleration limits."""
        from stack.runtime.stages.command import clamp_to_robot

        latest = self._take("cmd")
        dt = 1.0 / self.io.cmd_rate_hz if self._last_tick is None else max(0.0, now - self._last_tick)
        self._last_tick = now
        if latest is None:
            v, omega, reason = 0.0, 0.0, "no_command"
        elif now - latest[1] > self.io.cmd_timeout_s:
            v, omega, reason = 0.0, 0.0, "command_timeout"
        else:
            cmd = latest[0]
            v, omega, reason = float(cmd.v), float(cmd.omega), cmd.reason
        self._target = (v, omega)
        if not (np.isfinite(v) and np.isfinite(omega)):
            v, omega, reason = 0.0, 0.0, "non_finite_command"
        v, omega = clamp_to_robot(v, omega, self.robot.robot)
        v, omega = limit_acceleration(v, omega, self._prev, dt, self.robot.robot)
        self._prev = (v, omega)
        return VelocityCommand(now, v, omega, reason)

    def publish_command(self, now: float | None = None) -> VelocityCommand:
        """Publish one cmd_vel (see :meth:`command`)."""
        now = self.monotonic() if now is None else now
        cmd = self.command(now)
        twist = encode_command(cmd)[0][2]
        if self.io.cmd_vel_stamped:
            stamp = self.clock.at(now)
            twist = T["geometry_msgs/msg/TwistStamped"](
                header=header(max(0.0, stamp or 0.0), self.robot.base_frame), twist=twist
            )
        self._publish("cmd", twist)
        self.last_cmd = cmd
        return cmd

    def _fresh(self, topic: str) -> Any:
        """The newest value of ``topic`` when it was not published yet (None otherwise)."""
        with self._lock:
            item, version = self._latest.get(topic), self._versions.get(topic, 0)
        if item is None or self._sent.get(topic) == version:
            return None
        self._sent[topic] = version
        return item[0]

    def publish_others(self, now: float | None = None) -> None:
        """Publish what changed: costmaps (at most ``map_rate_hz``), plans, goal; diagnostics at its rate. A
        value that does not encode is logged (rate-limited) and counted per output; the others still go."""
        now = self.monotonic() if now is None else now
        if now - self._last_map >= 1.0 / self.io.map_rate_hz:
            snap = self._fresh("map")
            if snap is not None:
                self._last_map = now
                for name, cm in (("local_costmap", snap.local_inflated), ("global_costmap", snap.global_)):
                    if cm is not None:
                        self._guarded(
                            name, lambda cm=cm: encode_costmap(replace(cm, t=self.robot_time(cm.t)))[0][2]
                        )
        for name in ("global_plan", "local_plan"):
            plan = self._fresh(name)
            if plan is not None:
                self._guarded(name, lambda p=plan: encode_path(replace(p, t=self.robot_time(p.t)))[0][2])
        goal = self._fresh("goal")
        key = None if goal is None else (goal.id, goal.x, goal.y, goal.frame)
        if goal is not None and key != self._goal_key:  # the goal itself, not its progress, is news
            self._goal_key = key
            self._guarded("goal", lambda: encode_goal(goal, t=self.robot_time(goal.t_start))[0][2])
        if now - self._last_diag >= 1.0 / self.io.diagnostics_rate_hz:
            self._last_diag = now
            self._guarded("diagnostics", self.diagnostics)

    def _due_in(self, now: float) -> float:
        """Seconds from monotonic ``now`` until the map thread has something to publish: 0 for an unsent
        plan or goal, the map slot's opening for an unsent map, else the next diagnostics. Called with
        ``self._lock`` held."""
        due = self._last_diag + 1.0 / self.io.diagnostics_rate_hz - now
        for topic in NEWS_TOPICS:
            version = self._versions.get(topic, 0)
            if version and self._sent.get(topic) != version:
                opens = self._last_map + 1.0 / self.io.map_rate_hz - now if topic == "map" else 0.0
                due = min(due, opens)
        return max(0.0, due)

    def _guarded(self, name: str, build: Callable[[], Any]) -> None:
        """Build and publish one output; a failure is counted in ``failures`` and logged once per interval."""
        try:
            msg = build()
            if msg is not None:
                self._publish(name, msg)
        except Exception as e:  # noqa: BLE001 - one bad value must not stop the other outputs or cmd_vel
            n = self.failures[name] = self.failures.get(name, 0) + 1
            now = time.monotonic()
            if now - self._failure_logged.get(name, -np.inf) >= FAILURE_LOG_INTERVAL_S:
                self._failure_logged[name] = now
                log.warning("ros2 outputs: %s not published (%d failures so far): %r", name, n, e)

    def diagnostics(self) -> Any | None:
        """DiagnosticArray (rosbags class) of every stage: rate, latency and state from the runner's
        summaries, else the states of the newest ``health`` snapshot (None when neither is known)."""
        stamp = self.clock.now() or 0.0
        if self.stats is not None:
            stages = {
                name: SimpleNamespace(**{k: s[k] for k in DIAGNOSTIC_KEYS if s.get(k) is not None})
                for name, s in self.stats().items()
            }
            return encode_stage_status(stages, t=max(0.0, stamp))[0][2]
        health = self._take("health")
        if health is None:
            return None
        return encode_stage_status(health[0].stages, t=max(0.0, stamp))[0][2]

    def tick(self, now: float | None = None) -> None:
        """The command, then whatever else is due (both threads' work, once, on the caller's thread)."""
        now = self.monotonic() if now is None else now
        self.publish_command(now)
        self.publish_others(now)

    # -- goal input -------------------------------------------------------------------------------
    def _on_goal(self, msg: Any, mono: float) -> None:  # noqa: ARG002 - the callback contract
        frame = str(msg.header.frame_id).lstrip("/") or self.robot.odom_frame
        p = msg.pose.position
        try:
            if frame not in (self.robot.odom_frame, self.robot.map_frame):
                raise ValueError(
                    f"frame_id: {frame!r} is neither {self.robot.odom_frame!r} nor {self.robot.map_frame!r}"
                )
            refusal = self.goal_gate() if self.goal_gate is not None else None
            if refusal is not None:
                raise ValueError(refusal)
            kind = "map" if frame == self.robot.map_frame else "odom"
            gid = self.goals(float(p.x), float(p.y), kind)
        except ValueError as e:  # GoalRejected is a ValueError naming the field
            self.goal_inputs["rejected"] += 1
            self.goal_inputs["last_rejection"] = str(e)
            log.warning("ros2: goal on %s refused: %s", self.io.goal_input_topic, e)
            return
        self.goal_inputs["accepted"] += 1
        log.info("ros2: goal %s (%.2f, %.2f) in %s from %s", gid, p.x, p.y, frame, self.io.goal_input_topic)

    # -- threads ----------------------------------------------------------------------------------
    def start(self) -> None:
        """Start publishing: the command thread (``cmd_rate_hz``, a changed command at once) and the map
        thread (costmaps, plans, goal as they arrive; diagnostics at their rate)."""
        if self._threads:
            return
        self._stop.clear()
        self._cmd_wake.clear()
        self._threads = [
            threading.Thread(target=self._run_commands, name="ros2-cmd-vel", daemon=True),
            threading.Thread(target=self._run_maps, name="ros2-outputs", daemon=True),
        ]
        for th in self._threads:
            th.start()

    def _run_commands(self) -> None:
        period = 1.0 / self.io.cmd_rate_hz
        next_t = time.monotonic()
        while not self._stop.is_set():
            try:
                self.publish_command()
            except Exception as e:  # noqa: BLE001 - keep publishing: the next period may succeed
                log.error("ros2 outputs: cmd_vel not published: %r", e)
            next_t += period
            delay = next_t - time.monotonic()
            if delay < -period:  # fell behind (a suspended process): restart the grid
                next_t, delay = time.monotonic(), 0.0
            if self._cmd_wake.wait(max(0.0, delay)):
                self._cmd_wake.clear()
                next_t = time.monotonic()  # the new command now, then the fixed rate again from it

    def _run_maps(self) -> None:
        while not self._stop.is_set():
            try:
                self.publish_others()
            except Exception as e:  # noqa: BLE001 - the next value may publish
                log.error("ros2 outputs: publishing failed: %r", e)
            with self._news:
                if self._stop.is_set():
                    return
                due = self._due_in(self.monotonic())
                if due > 0.0:
                    self._news.wait(due)  # on_publish notifies under this lock: no news is missed

    def stop(self) -> None:
        """Stop both threads, then publish one last zero command."""
        self._stop.set()
        self._cmd_wake.set()
        with self._news:
            self._news.notify_all()
        for th in self._threads:
            th.join(timeout=2.0)
        self._threads = []
        with self._lock:
            self._latest.pop("cmd", None)
        try:
            self.publish_command()
        except Exception as e:  # noqa: BLE001 - shutting down: the robot's own timeout is the last line
            log.warning("ros2 outputs: final zero cmd_vel not published: %r", e)

    def close(self) -> None:
        """Stop and leave the DDS domain (when this object created the node)."""
        self.stop()
        if self._own_binding:
            self.binding.node.close()

    def info(self) -> dict[str, Any]:
        """What was published, the last command and the goal input's counts (plain data)."""
        c = self.last_cmd
        return {
            "published": dict(self.published),
            "failures": dict(self.failures),
            "cmd": {"v": c.v, "omega": c.omega, "reason": c.reason},
            "goal_input": dict(self.goal_inputs) if self.io.goal_input else None,
        }
