"""Localization stage: the pose the perception, mapping, planning and mission stages use.

Frames (robot_localization's two-filter pattern, REP 105):

- ``truth_state`` (from the source): the simulator's ground truth in the world file's frame; only the
  benchmark's scoring, the simulator and this stage's start pose read it.
- ``state``: base_link in ``odom``, continuous (never jumps). With ``localization.kind: truth`` it is the
  source's ``truth_state`` object itself; with ``ekf`` the odom filter's estimate (wheel odometry + IMU).
  Perception, the robot-centric and global costmaps and the local planner use it.
- ``map_state``: base_link in ``map`` (the world file's frame, GNSS-corrected), published with ``ekf`` only;
  ``map_odom``: the map -> odom transform (``Pose3D``) from the two filters, published with it. Goals given
  in ``map`` are brought into ``odom`` through it by the planners, and the mission manager judges them on
  ``map_state``. Without ``map_odom`` (truth mode) map and odom coincide.

Both filters start at the source's first pose (the robot's known start, like ``initial_state``). A filter
with no measurement for ``stale_timeout_s``, one sensor's updates rejected by Mahalanobis gating
``max_rejections`` times in a row, a non-finite estimate or a covariance beyond its bound publishes
``LocalizationHealth(diverged=True, reason=...)``: the command gate stops the robot and ``/status`` shows
the reason.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from stack.config import StackConfig
from stack.core import Pose3D, RobotState
from stack.localization import EKF
from stack.localization.loop import resolve_filter
from stack.localization.navsat import map_to_odom
from stack.runtime.snapshots import LocalizationHealth
from stack.runtime.stage import Inputs, ResetStage, Stage

log = logging.getLogger(__name__)

#: Measurement topic -> the ``SensorConfig.kind`` of the filter inputs that read it.
MEASUREMENT_TOPICS = {"imu": "imu", "odom": "odometry", "gnss": "gnss"}


def goal_in_odom(x: float, y: float, frame: str, map_odom: Pose3D | None) -> tuple[float, float]:
    """A goal (``frame`` ``map`` or ``odom``) in the odom frame: through ``map_odom`` (T_map_odom) for a
    map goal while one is known, unchanged otherwise."""
    if frame != "map" or map_odom is None:
        return x, y
    p = np.linalg.inv(map_odom.matrix()) @ np.array([x, y, 0.0, 1.0])
    return float(p[0]), float(p[1])


def sensor_on_estimate(sensor_pose: Pose3D, truth: RobotState | None, state: RobotState) -> Pose3D:
    """The pose of a sensor whose ``sensor_pose`` the source stamped with the true robot pose, re-anchored
    on the estimated ``state`` through the rigid mount (T_base_sensor = truth^-1 * sensor): the points land
    where the robot believes it is. Unchanged when ``state`` is the truth itself."""
    if truth is None or state is truth:
        return sensor_pose
    T_base_sensor = np.linalg.inv(truth.pose.matrix()) @ sensor_pose.matrix()
    return Pose3D.from_matrix(state.pose.matrix() @ T_base_sensor)


class _Filter:
    """One EKF of the pair with its health bookkeeping."""

    def __init__(self, role: str, ekf: EKF) -> None:
        self.role = role
        self.ekf = ekf
        self.topics = {
            topic: [n for n, s in ekf.config.sensors.items() if s.kind == kind]
            for topic, kind in MEASUREMENT_TOPICS.items()
        }
        self.last_measurement_t: float | None = None
        self.streak = {n: 0 for n in ekf.config.sensors}  # updates rejected in a row
        self._counts = {n: (0, 0) for n in ekf.config.sensors}

    def add(self, topic: str, measurement: Any, t: float) -> None:
        names = self.topics.get(topic, [])
        for name in names:
            self.ekf.add(name, measurement)
        if names:
            self.last_measurement_t = t

    def gating(self) -> str | None:
        """Update the rejection streaks from the filter's counters; a reason once one is too long."""
        worst = None
        for name, st in self.ekf.status.items():
            fused, rejected = st.fused - self._counts[name][0], st.rejected - self._counts[name][1]
            self._counts[name] = (st.fused, st.rejected)
            if fused > 0:
                self.streak[name] = 0
            elif rejected > 0:
                self.streak[name] += rejected
            if worst is None or self.streak[name] > self.streak[worst]:
                worst = name
        return worst


class LocalizationStage(Stage):
    """Publishes ``state`` (and with the EKF ``map_state``, ``map_odom``) and ``localization`` health."""

    name = "localization"
    inputs = ("truth_state", "imu", "odom", "gnss")
    outputs = ("state", "map_state", "map_odom", "localization")

    def __init__(self, config: StackConfig):
        super().__init__(config)
        self.filters: list[_Filter] = []
        self._last: dict[str, Any] = {}  # newest measurement object fed per topic (the bus keeps the latest)
        self._started = False
        self._t_start = 0.0
        self.health = LocalizationHealth(0.0, False)

    def rate_hz(self) -> float:
        loc = self.config.localization
        return self.config.runner.physics_hz if loc.kind == "truth" else loc.rate_hz

    def setup(self) -> None:
        loc = self.config.localization
        self.filters, self._last, self._started = [], {}, False
        self.health = LocalizationHealth(self.now, False)
        if loc.kind != "ekf":
            return
        self.filters.append(_Filter("odom", EKF(resolve_filter(loc.odom_filter))))
        if loc.map_filter:
            self.filters.append(_Filter("map", EKF(resolve_filter(loc.map_filter))))

    def configure(self, old: StackConfig, new: StackConfig) -> None:
        if new.localization != old.localization:
            self.setup()

    def on_reset(self, command: ResetStage) -> None:
        self.setup()

    def step(self, inputs: Inputs, t: float) -> dict[str, Any] | None:
        truth: RobotState | None = inputs["truth_state"]
        if not self.filters:  # truth: the source's pose, the same object, only when it is new
            return {"state": truth} if truth is not None and inputs.is_fresh("truth_state") else None
        if not self._started:
            if truth is None:
                return None
            for f in self.filters:
                f.ekf.set_initial_pose(truth.pose)
            self._started, self._t_start = True, t
        for topic in MEASUREMENT_TOPICS:
            m = inputs[topic]
            if m is not None and m is not self._last.get(topic):
                self._last[topic] = m
                for f in self.filters:
                    f.add(topic, m, t)
        estimates = {f.role: f.ekf.step(t) for f in self.filters}
        out: dict[str, Any] = {"state": estimates["odom"].robot_state()}
        if "map" in estimates:
            out["map_state"] = estimates["map"].robot_state()
            out["map_odom"] = map_to_odom(out["map_state"].pose, out["state"].pose)
        reason = self._diverged(estimates, t)
        if reason is not None or self.health.diverged:
            if reason != (self.health.reason or None):
                log.warning("localization %s at t=%.2f", reason or "recovered", t)
            self.health = LocalizationHealth(t, reason is not None, reason or "")
        else:
            self.health = LocalizationHealth(t, False)
        out["localization"] = self.health
        return out

    def _diverged(self, estimates: dict[str, Any], t: float) -> str | None:
        loc = self.config.localization
        for f in self.filters:
            est = estimates[f.role]
            if not (np.all(np.isfinite(est.x)) and np.all(np.isfinite(est.P))):
                return f"{f.role} filter: non-finite estimate"
            ref = f.last_measurement_t if f.last_measurement_t is not None else self._t_start
            if t - ref > loc.stale_timeout_s:
                return (
                    f"{f.role} filter stale: no measurement for {t - ref:.2f} s "
                    f"(timeout {loc.stale_timeout_s:g} s)"
                )
            worst = f.gating()
            if worst is not None and f.streak[worst] >= loc.max_rejections:
                return f"{f.role} filter: {worst} rejected by gating {f.streak[worst]} times in a row"
            v_sigma = float(np.sqrt(est.P[6, 6]))
            if v_sigma > loc.max_velocity_sigma:
                return f"{f.role} filter: speed sigma {v_sigma:.2f} m/s > {loc.max_velocity_sigma:g}"
            if f.role == "map":
                p_sigma = float(np.sqrt(max(est.P[0, 0], est.P[1, 1])))
                if p_sigma > loc.max_position_sigma_m:
                    return f"map filter: position sigma {p_sigma:.2f} m > {loc.max_position_sigma_m:g}"
        return None

    def info(self) -> dict[str, Any]:
        return {
            "kind": self.config.localization.kind,
            "diverged": self.health.diverged,
            "reason": self.health.reason or None,
            "sensors": {f.role: f.ekf.report() for f in self.filters},
        }
