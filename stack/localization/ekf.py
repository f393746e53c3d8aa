"""A robot_localization-style extended Kalman filter on filterpy's ``ExtendedKalmanFilter``.

Measurements are queued with their own timestamps and fused in time order each time :meth:`EKF.step` runs:
predict to the measurement's time, gate each part (pose / twist / acceleration) with its Mahalanobis
threshold, update. A measurement older than the filter's time is handled like robot_localization's
``smooth_lagged_data``: the filter is rolled back to the last saved state before it and the later
measurements are fused again; beyond ``history_length`` (or with smoothing off) it is dropped and reported.
"""

from __future__ import annotations

import heapq
import itertools
import logging
from collections import deque
from dataclasses import dataclass
from typing import Literal

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from stack.core import Pose3D, RobotState, matrix_to_rpy, rpy_to_matrix, wrap_angle
from stack.localization.config import EKFConfig
from stack.localization.measurements import GnssFix, ImuMeasurement, Measurement, OdometryMeasurement
from stack.localization.model import ANGLE_INDICES, TWO_D_INDICES, transition, transition_jacobian
from stack.localization.navsat import NavSatTransform
from stack.localization.observations import (
    Observation,
    differential_twist,
    imu_base_orientation,
    imu_observations,
    make_observation,
    odometry_observations,
    pose_to_base,
    relative_pose,
)

log = logging.getLogger(__name__)
EventKind = Literal[
    "timeout", "recovered", "rejected", "late_refiltered", "late_dropped", "navsat_initialized"
]


@dataclass(frozen=True)
class FilterState:
    """Estimate at ``t``: ``x`` (15,) in robot_localization's order, ``P`` (15, 15), in ``frame``."""

    t: float
    x: np.ndarray
    P: np.ndarray
    frame: str = "odom"

    @property
    def pose(self) -> Pose3D:
        return Pose3D(*(float(v) for v in self.x[:6]))

    def robot_state(self) -> RobotState:
        """As the stack's :class:`RobotState` (forward speed, yaw rate)."""
        return RobotState(
            t=self.t, pose=self.pose, v=float(self.x[6]), omega=float(self.x[11]), frame=self.frame
        )


@dataclass
class SensorStatus:
    """Bookkeeping of one input: received / fused / rejected parts, late data, timeouts."""

    name: str
    kind: str
    received: int = 0
    fused: int = 0
    rejected: int = 0
    late_refiltered: int = 0
    late_dropped: int = 0
    last_t: float | None = None
    timed_out: bool = False
    timeouts: int = 0


@dataclass(frozen=True)
class FilterEvent:
    """Something worth reporting: a timeout, a rejection, late data, the navsat datum."""

    t: float
    sensor: str
    kind: EventKind
    detail: str = ""


class _Kalman(ExtendedKalmanFilter):
    """filterpy's EKF with the nonlinear 15-state transition as its prediction."""

    dt = 0.0

    def predict_x(self, u: object = 0) -> None:
        self.x = transition(self.x[:, 0], self.dt)[:, None]


class EKF:
    """The filter: ``add(sensor, measurement)`` queues; ``step(t)`` fuses what is due, returns the state."""

    def __init__(self, config: EKFConfig | None = None, *, max_events: int = 2000) -> None:
        self.config = config or EKFConfig()
        self.kf = _Kalman(dim_x=15, dim_z=1)
        self.kf.x = np.zeros((15, 1))
        self.kf.P = np.diag(self.config.initial_covariance).astype(float)
        self._Q = np.diag(self.config.process_noise).astype(float)
        self.t: float | None = None
        self.navsat = NavSatTransform(self.config.navsat)
        self.status = {n: SensorStatus(n, s.kind) for n, s in self.config.sensors.items()}
        self.events: deque[FilterEvent] = deque(maxlen=max_events)
        self._queue: list[tuple[float, int, str, Measurement]] = []
        self._seq = itertools.count()
        self._history: deque[tuple[float, np.ndarray, np.ndarray, dict]] = deque()
        self._done: deque[tuple[tuple[float, int, str, Measurement], int, int]] = deque()
        self._free = np.ones(15, bool)  # states a measurement may update (2D mode freezes some)
        if self.config.two_d_mode:
            self._free[TWO_D_INDICES] = False
        self._is_angle = np.isin(np.arange(15), ANGLE_INDICES)
        self._memory: dict[str, object] = {}  # per-sensor first / previous poses, last IMU heading
        self._started_at: float | None = None

    # ---------------------------------------------------------------- public API
    def add(self, sensor: str, measurement: Measurement) -> None:
        """Queue a measurement of the input ``sensor`` (a key of ``config.sensors``)."""
        if sensor not in self.config.sensors:
            raise KeyError(f"unknown sensor {sensor!r}; configured: {sorted(self.config.sensors)}")
        self.status[sensor].received += 1
        heapq.heappush(self._queue, (float(measurement.t), next(self._seq), sensor, measurement))

    def set_initial_pose(self, pose: Pose3D) -> None:
        """Start from a known pose (robot_localization's ``initial_state``): before the first measurement,
        which then sets only the parts it measures."""
        if self.t is not None:
            raise RuntimeError("set_initial_pose before the first measurement is fused")
        self.kf.x[:6, 0] = [pose.x, pose.y, pose.z, pose.roll, pose.pitch, pose.yaw]
        self._enforce_2d()

    def step(self, t: float) -> FilterState:
        """Fuse every queued measurement stamped <= ``t`` in time order, check timeouts, return the state
        predicted to ``t`` (the filter itself stays at its last measurement's time)."""
        if self._started_at is None:
            self._started_at = t
        while self._queue and self._queue[0][0] <= t:
            item = heapq.heappop(self._queue)
            if self.t is not None and item[0] < self.t - 1e-9 and not self._roll_back(item):
                continue
            self._process(*item)
        self._check_timeouts(t)
        return self.predicted(t)

    @property
    def state(self) -> FilterState:
        """Estimate at the filter's own time (its last fused measurement)."""
        return FilterState(self.t or 0.0, self.kf.x[:, 0].copy(), self.kf.P.copy(), self.config.world_frame)

    def predicted(self, t: float) -> FilterState:
        """Estimate predicted to ``t`` without changing the filter."""
        x, P = self.kf.x[:, 0], self.kf.P
        dt = t - (self.t if self.t is not None else t)
        if dt > 0:
            F = transition_jacobian(x, dt)
            x, P = transition(x, dt), F @ P @ F.T + self._Q * dt
        return FilterState(t, x.copy(), P.copy(), self.config.world_frame)

    def last_pending_stamp(self) -> float | None:
        """Latest stamp still queued (measurements stamped after the last step), or None."""
        return max((item[0] for item in self._queue), default=None)

    def report(self) -> dict[str, dict]:
        """Per-input status as plain dicts (for logs and JSON)."""
        return {n: dict(vars(s)) for n, s in self.status.items()}

    # ---------------------------------------------------------------- internals
    def _event(self, t: float, sensor: str, kind: EventKind, detail: str = "") -> None:
        self.events.append(FilterEvent(t, sensor, kind, detail))
        if kind in ("timeout", "late_dropped", "navsat_initialized"):
            log.warning("%s %s at t=%.3f %s", sensor, kind, t, detail)

    def _check_timeouts(self, t: float) -> None:
        for name, cfg in self.config.sensors.items():
            st = self.status[name]
            if cfg.timeout <= 0 or st.timed_out:
                continue
            ref = st.last_t if st.last_t is not None else self._started_at
            if ref is not None and t - ref > cfg.timeout:
                st.timed_out = True
                st.timeouts += 1
                self._event(t, name, "timeout", f"no data for {t - ref:.2f} s (timeout {cfg.timeout} s)")

    def _roll_back(self, item: tuple[float, int, str, Measurement]) -> bool:
        """Restore the last state saved before a late measurement and re-queue what came after it."""
        t_late, _, sensor, _ = item
        st = self.status[sensor]
        snap = None
        if self.config.smooth_lagged_data:
            while self._history and self._history[-1][0] > t_late:
                self._history.pop()
            snap = self._history[-1] if self._history else None
        if snap is None:
            st.late_dropped += 1
            self._event(t_late, sensor, "late_dropped", f"{self.t - t_late:.3f} s older than the filter")
            return False
        t_snap, x, P, memory = snap
        while self._done and self._done[-1][0][0] > t_snap:
            again, fused, rejected = self._done.pop()
            self.status[again[2]].fused -= fused  # counted again when re-fused
            self.status[again[2]].rejected -= rejected
            heapq.heappush(self._queue, again)
        self.t, self.kf.x, self.kf.P = t_snap, x.copy()[:, None], P.copy()
        self._memory = dict(memory)
        st.late_refiltered += 1
        self._event(t_late, sensor, "late_refiltered", f"rolled back to t={t_snap:.3f}")
        return True

    def _save(self, item: tuple[float, int, str, Measurement], fused: int, rejected: int) -> None:
        self._done.append((item, fused, rejected))
        self._history.append((self.t, self.kf.x[:, 0].copy(), self.kf.P.copy(), dict(self._memory)))
        horizon = self.t - self.config.history_length
        while len(self._history) > 1 and self._history[1][0] < horizon:
            self._history.popleft()
        while self._done and self._done[0][0][0] < self._history[0][0]:
            self._done.popleft()

    def _process(self, t: float, seq: int, sensor: str, meas: Measurement) -> None:
        st = self.status[sensor]
        st.last_t = t if st.last_t is None else max(st.last_t, t)
        if st.timed_out:
            st.timed_out = False
            self._event(t, sensor, "recovered")
        self._predict_to(t)
        observations = self._observations(sensor, meas)
        fused = rejected = 0
        if self.t is None:
            for obs in observations:
                self._initialise(obs)
            self.t = t
        else:
            fused, rejected = self._update(observations)
        st.fused += fused
        st.rejected += rejected
        self._save((t, seq, sensor, meas), fused, rejected)

    def _initialise(self, obs: Observation) -> None:
        """Like robot_localization, the first measurement sets the state parts it measures."""
        x = self.kf.x[:, 0]
        x[obs.idx] = obs.z
        self.kf.x = x[:, None]
        self._enforce_2d()
        self.t = obs.t

    def _predict_to(self, t: float) -> None:
        if self.t is None or t <= self.t:
            return
        dt = t - self.t
        self.kf.dt = dt
        self.kf.F = transition_jacobian(self.kf.x[:, 0], dt)
        self.kf.Q = self._Q * dt
        self.kf.predict()
        self._enforce_2d()
        self.t = t

    def _enforce_2d(self) -> None:
        if not self.config.two_d_mode:
            return
        i = TWO_D_INDICES
        self.kf.x[i, 0] = 0.0
        self.kf.P[i, :] = 0.0
        self.kf.P[:, i] = 0.0
        self.kf.P[i, i] = 1e-9

    def _update(self, observations: list[Observation]) -> tuple[int, int]:
        """Gate each part with its own Mahalanobis threshold, then fuse the accepted parts in one filterpy
        update. Returns (fused, rejected) part counts."""
        x, P = self.kf.x[:, 0], self.kf.P
        keep: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        rejected = 0
        for obs in observations:
            free = self._free[obs.idx]
            idx, zi, Ri = obs.idx[free], obs.z[free], obs.R[free][:, free]
            if idx.size == 0:
                continue
            y = zi - x[idx]
            ang = self._is_angle[idx]
            y[ang] = wrap_angle(y[ang])
            S = P[idx[:, None], idx] + Ri
            d2 = float(y @ np.linalg.solve(S, y))
            if d2 > obs.threshold**2:
                rejected += 1
                self._event(
                    obs.t, obs.sensor, "rejected", f"{obs.group}: Mahalanobis {d2**0.5:.1f} > {obs.threshold}"
                )
            else:
                keep.append((idx, zi, Ri))
        if not keep:
            return 0, rejected
        idx = np.concatenate([i for i, _, _ in keep])
        z = np.concatenate([zi for _, zi, _ in keep])[:, None]
        R = np.zeros((idx.size, idx.size))
        k = 0
        for i, _, Ri in keep:
            R[k : k + i.size, k : k + i.size] = Ri
            k += i.size
        H = np.zeros((idx.size, 15))
        H[np.arange(idx.size), idx] = 1.0
        ang = self._is_angle[idx]

        def residual(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            r = a - b
            r[ang] = wrap_angle(r[ang])
            return r

        self.kf.update(z, lambda _x: H, lambda s: H @ s, R=R, residual=residual)
        self.kf.x[3:6, 0] = wrap_angle(self.kf.x[3:6, 0])
        self._enforce_2d()
        return len(keep), rejected

    # ---------------------------------------------------------------- measurement -> observations
    def _observations(self, sensor: str, meas: Measurement) -> list[Observation]:
        cfg = self.config.sensors[sensor]
        rpy = self.kf.x[3:6, 0]
        if isinstance(meas, GnssFix):
            return self._gnss_observations(sensor, meas)
        if isinstance(meas, ImuMeasurement):
            R_wb = imu_base_orientation(meas, cfg)
            override, diff = None, None
            if R_wb is not None:
                self._memory["heading"] = matrix_to_rpy(R_wb)[2]
                cov = np.eye(6)
                cov[3:, 3:] = meas.orientation_cov if meas.orientation_cov is not None else np.eye(3) * 1e-2
                override, diff = self._pose_modes(sensor, meas.t, Pose3D(0, 0, 0, *matrix_to_rpy(R_wb)), cov)
            obs = imu_observations(meas, cfg, sensor, state_rpy=rpy, orientation_override=override)
        elif isinstance(meas, OdometryMeasurement):
            override, diff = None, None
            if meas.pose is not None:
                cov = meas.pose_cov if meas.pose_cov is not None else np.eye(6) * 1e-2
                override, diff = self._pose_modes(sensor, meas.t, pose_to_base(meas.pose, cfg), cov)
            obs = odometry_observations(meas, cfg, sensor, pose_override=override)
        else:
            raise TypeError(f"unsupported measurement {type(meas).__name__}")
        if diff is not None:  # differential: the pose part became a velocity
            obs = diff + [o for o in obs if o.group != "pose"]
        return obs

    def _pose_modes(
        self, sensor: str, t: float, pose: Pose3D, cov: np.ndarray
    ) -> tuple[Pose3D | None, list[Observation] | None]:
        """Relative / differential handling of a pose input: (the pose to fuse instead of the measured one
        or None;
        velocity observations replacing the pose when differential, else None)."""
        cfg = self.config.sensors[sensor]
        if cfg.relative:
            first = self._memory.setdefault(f"first:{sensor}", pose)
            pose = relative_pose(first, pose)
        if not cfg.differential:
            return (pose if cfg.relative else None), None
        prev = self._memory.get(f"prev:{sensor}")
        self._memory[f"prev:{sensor}"] = (t, pose)
        out: list[Observation] = []
        tw = differential_twist(prev[1], prev[0], pose, t) if prev is not None else None
        if tw is not None:
            dt = t - prev[0]
            diff_cfg = cfg.model_copy(update={"config": [False] * 6 + list(cfg.config[:6]) + [False] * 3})
            obs = make_observation(t, sensor, "twist", tw, 2.0 * np.asarray(cov) / dt**2, cfg=diff_cfg)
            if obs is not None:
                out.append(obs)
        return None, out

    def _gnss_observations(self, sensor: str, fix: GnssFix) -> list[Observation]:
        cfg = self.config.sensors[sensor]
        if fix.status < self.config.navsat.min_status or not np.isfinite(fix.latitude):
            return []
        x = self.kf.x[:, 0]
        if not self.navsat.initialized:
            if self.config.navsat.yaw_source == "imu":
                heading = self._memory.get("heading")
                if heading is None:
                    return []  # wait for an IMU heading, as navsat_transform does
            else:
                heading = float(x[5])
            self.navsat.initialize(
                fix, x[:3] + rpy_to_matrix(*x[3:6]) @ np.asarray(cfg.mount.xyz), x[5], heading
            )
            self._event(fix.t, sensor, "navsat_initialized", f"datum {self.navsat.plane.datum}")
        p = self.navsat.to_world(fix) - rpy_to_matrix(*x[3:6]) @ np.asarray(cfg.mount.xyz)
        cov3 = fix.cov if fix.cov is not None else np.eye(3) * 4.0
        cov = np.eye(6)
        cov[:3, :3] = self.navsat.cov_to_world(np.asarray(cov3, dtype=float))
        obs = make_observation(fix.t, sensor, "pose", np.concatenate([p, np.zeros(3)]), cov, cfg=cfg)
        return [] if obs is None else [obs]
