"""Simulated IMU / wheel odometry / GNSS (stack/sim/sensors.py) and the EKF fed with them."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stack.core import Pose3D, RobotState
from stack.localization import EKF, GnssFix, ImuMeasurement, load_ekf_config
from stack.sim.sensors import SimSensorsConfig, SimulatedSensors

ROOT = Path(__file__).resolve().parents[3]


def _circle(t: float, v: float = 1.0, w: float = 0.1) -> RobotState:
    yaw = w * t
    return RobotState(t, Pose3D(v / w * np.sin(yaw), v / w * (1 - np.cos(yaw)), 0.46, 0.0, 0.0, yaw), v, w)


def test_rates_noise_and_seeding():
    a, b = SimulatedSensors(seed=4), SimulatedSensors(seed=4)
    out = [m for k in range(501) for m in a.observe(_circle(0.01 * k))]
    kinds = [n for n, _ in out]
    assert kinds.count("imu") == 251 and kinds.count("odom") == 101 and kinds.count("gnss") == 26
    again = [m for k in range(501) for m in b.observe(_circle(0.01 * k))]
    assert all(
        np.array_equal(x[1].angular_velocity, y[1].angular_velocity)
        for x, y in zip(out, again, strict=True)
        if x[0] == "imu"
    )
    imu = [m for n, m in out if n == "imu" and isinstance(m, ImuMeasurement)][5:]
    acc = np.mean([m.linear_acceleration for m in imu], axis=0)
    # specific force: gravity up + centripetal v*w = 0.1 m/s^2 to the left, within the bias
    np.testing.assert_allclose(acc, [0.0, 0.1, 9.80665], atol=0.15)
    fixes = [m for n, m in out if n == "gnss" and isinstance(m, GnssFix)]
    enu = np.array([a.plane.to_enu(f.latitude, f.longitude, f.altitude) for f in fixes])
    truth = np.array([[_circle(f.t).pose.x, _circle(f.t).pose.y] for f in fixes])
    err = enu[:, :2] - truth
    assert 0.1 < err.std() < 0.6  # configured sigma 0.3 m


def test_ekf_with_simulated_gnss_beats_dead_reckoning():
    sensors = SimulatedSensors(SimSensorsConfig(yaw_bias=0.05), seed=1)
    odom = EKF(load_ekf_config(ROOT / "settings/localization/sim_odom.yaml"))
    gnss = EKF(load_ekf_config(ROOT / "settings/localization/sim_gnss.yaml"))
    err_o, err_g = [], []
    for k in range(1, 3001):  # 60 s at 50 Hz
        s = _circle(0.02 * k)
        for name, meas in sensors.observe(s):
            gnss.add(name, meas)
            if name != "gnss":
                odom.add(name, meas)
        if k % 5 == 0:
            err_o.append(np.hypot(*(odom.step(s.t).x[:2] - [s.pose.x, s.pose.y])))
            err_g.append(np.hypot(*(gnss.step(s.t).x[:2] - [s.pose.x, s.pose.y])))
    assert np.sqrt(np.mean(np.square(err_g))) < 0.3
    assert err_o[-1] > 2 * err_g[-1]
    assert gnss.status["gnss"].fused > 250
