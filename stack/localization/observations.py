"""Sensor measurements -> masked 15-state observations (mount transform, gravity removal, covariances)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.spatial.transform import Rotation

from stack.core import Pose3D, matrix_to_rpy, rpy_to_matrix
from stack.localization.config import SensorConfig
from stack.localization.measurements import ImuMeasurement, OdometryMeasurement

Group = Literal["pose", "twist", "accel"]
_GROUP_SLICE = {"pose": slice(0, 6), "twist": slice(6, 12), "accel": slice(12, 15)}
_DEFAULT_VAR = {"pose": 1e-2, "twist": 1e-2, "accel": 1e-1}


@dataclass(frozen=True)
class Observation:
    """A measurement of the states ``idx`` (k,): values ``z`` (k,), covariance ``R`` (k, k)."""

    t: float
    sensor: str
    group: Group
    idx: np.ndarray
    z: np.ndarray
    R: np.ndarray
    threshold: float

    @property
    def mask(self) -> np.ndarray:
        """(15,) bool of the measured states."""
        m = np.zeros(15, bool)
        m[self.idx] = True
        return m


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """(4,) x, y, z, w -> 3x3 rotation."""
    return Rotation.from_quat(np.asarray(q, dtype=float)).as_matrix()


def rotate_cov(R: np.ndarray, cov: np.ndarray | None, default: float) -> np.ndarray:
    """Rotate a 3x3 covariance into another frame (diagonal ``default`` when unknown)."""
    if cov is None or not np.all(np.isfinite(cov)) or cov[0, 0] < 0:
        return np.eye(3) * default
    return R @ cov @ R.T


def make_observation(
    t: float, sensor: str, group: Group, values: np.ndarray, cov: np.ndarray, *, cfg: SensorConfig
) -> Observation | None:
    """Place ``values`` / ``cov`` of one group in an observation; None when the config fuses none of it."""
    sl = _GROUP_SLICE[group]
    sel = np.flatnonzero(cfg.mask()[sl])
    if sel.size == 0:
        return None
    cov = np.asarray(cov, dtype=float)[sel[:, None], sel]
    cov[np.diag_indices(sel.size)] = np.maximum(np.diag(cov), cfg.min_variance)
    threshold = {
        "pose": cfg.pose_rejection_threshold,
        "twist": cfg.twist_rejection_threshold,
        "accel": cfg.accel_rejection_threshold,
    }[group]
    return Observation(t, sensor, group, sel + sl.start, np.asarray(values, dtype=float)[sel], cov, threshold)


def imu_base_orientation(meas: ImuMeasurement, cfg: SensorConfig) -> np.ndarray | None:
    """3x3 rotation world <- base_link from the IMU orientation and its mount (R_wb = R_wi R_bi^T)."""
    if meas.orientation is None:
        return None
    return quaternion_to_matrix(meas.orientation) @ cfg.mount.rotation().T


def imu_observations(
    meas: ImuMeasurement,
    cfg: SensorConfig,
    sensor: str,
    *,
    state_rpy: np.ndarray,
    orientation_override: Pose3D | None = None,
) -> list[Observation]:
    """Orientation (pose group), angular velocity (twist) and linear acceleration (accel) in base_link.

    Gravity is removed with the IMU's own orientation when it has one, else with the filter's (``state_rpy``).
    ``orientation_override`` replaces the orientation (relative mode).
    """
    out: list[Observation] = []
    R_bi = cfg.mount.rotation()
    R_wb = imu_base_orientation(meas, cfg)
    if orientation_override is not None:
        R_wb = orientation_override.rotation()
    if R_wb is not None:
        pose = np.zeros(6)
        pose[3:] = matrix_to_rpy(R_wb)
        cov = np.eye(6)
        cov[3:, 3:] = rotate_cov(R_bi, meas.orientation_cov, _DEFAULT_VAR["pose"])
        obs = make_observation(meas.t, sensor, "pose", pose, cov, cfg=cfg)
        if obs is not None:
            out.append(obs)
    if meas.angular_velocity is not None:
        tw = np.zeros(6)
        tw[3:] = R_bi @ np.asarray(meas.angular_velocity, dtype=float)
        cov = np.eye(6)
        cov[3:, 3:] = rotate_cov(R_bi, meas.angular_velocity_cov, _DEFAULT_VAR["twist"])
        obs = make_observation(meas.t, sensor, "twist", tw, cov, cfg=cfg)
        if obs is not None:
            out.append(obs)
    if meas.linear_acceleration is not None:
        acc = R_bi @ np.asarray(meas.linear_acceleration, dtype=float)
        if cfg.remove_gravitational_acceleration:
            R = R_wb if R_wb is not None else rpy_to_matrix(*state_rpy)
            acc = acc - R.T @ np.array([0.0, 0.0, cfg.gravity])
        cov = rotate_cov(R_bi, meas.linear_acceleration_cov, _DEFAULT_VAR["accel"])
        obs = make_observation(meas.t, sensor, "accel", acc, cov, cfg=cfg)
        if obs is not None:
            out.append(obs)
    return out


def pose_to_base(pose: Pose3D, cfg: SensorConfig) -> Pose3D:
    """Pose of a sensor frame in its world -> pose of base_link (T_wb = T_ws T_bs^-1)."""
    T_bs = np.eye(4)
    T_bs[:3, :3] = cfg.mount.rotation()
    T_bs[:3, 3] = cfg.mount.xyz
    return Pose3D.from_matrix(pose.matrix() @ np.linalg.inv(T_bs))


def odometry_observations(
    meas: OdometryMeasurement, cfg: SensorConfig, sensor: str, *, pose_override: Pose3D | None = None
) -> list[Observation]:
    """Pose (world frame of the source) and twist (rotated into base_link) of an odometry message."""
    out: list[Observation] = []
    R_bs = cfg.mount.rotation()
    pose = (
        pose_override
        if pose_override is not None
        else (pose_to_base(meas.pose, cfg) if meas.pose is not None else None)
    )
    if pose is not None:
        vals = np.array([pose.x, pose.y, pose.z, pose.roll, pose.pitch, pose.yaw])
        cov = meas.pose_cov if meas.pose_cov is not None else np.eye(6) * _DEFAULT_VAR["pose"]
        obs = make_observation(meas.t, sensor, "pose", vals, np.asarray(cov, dtype=float), cfg=cfg)
        if obs is not None:
            out.append(obs)
    if meas.twist is not None:
        tw = np.asarray(meas.twist, dtype=float)
        lin, ang = R_bs @ tw[:3], R_bs @ tw[3:]
        lin = lin - np.cross(ang, np.asarray(cfg.mount.xyz))  # lever arm: v_base = v_sensor - w x r
        cov6 = meas.twist_cov if meas.twist_cov is not None else np.eye(6) * _DEFAULT_VAR["twist"]
        cov6 = np.asarray(cov6, dtype=float)
        cov = np.zeros((6, 6))
        cov[:3, :3] = rotate_cov(R_bs, cov6[:3, :3], _DEFAULT_VAR["twist"])
        cov[3:, 3:] = rotate_cov(R_bs, cov6[3:, 3:], _DEFAULT_VAR["twist"])
        obs = make_observation(meas.t, sensor, "twist", np.concatenate([lin, ang]), cov, cfg=cfg)
        if obs is not None:
            out.append(obs)
    return out


def differential_twist(prev: Pose3D, prev_t: float, cur: Pose3D, cur_t: float) -> np.ndarray | None:
    """(6,) body-frame velocity that moves ``prev`` to ``cur`` in ``cur_t - prev_t`` seconds."""
    dt = cur_t - prev_t
    if dt <= 1e-9:
        return None
    delta = np.linalg.inv(prev.matrix()) @ cur.matrix()
    rpy = matrix_to_rpy(delta[:3, :3])
    return np.concatenate([delta[:3, 3], rpy]) / dt


def relative_pose(first: Pose3D, cur: Pose3D) -> Pose3D:
    """``first^-1 * cur``: the pose relative to the input's first one."""
    return Pose3D.from_matrix(np.linalg.inv(first.matrix()) @ cur.matrix())
