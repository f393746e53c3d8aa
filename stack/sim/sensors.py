"""Simulated localization sensors built from ground-truth :class:`RobotState` samples.

An IMU (orientation, angular velocity, specific force, with biases and white noise), skid-steer wheel
odometry (twist with a slip scale factor and noise) and a GNSS receiver (lat/lon with noise at 5 Hz around a
configured datum). Feed :meth:`SimulatedSensors.observe` every simulator step; it returns the measurements
due at that time, stamped with the state's time, ready for ``stack.localization.EKF.add``.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from stack.core import RobotState, matrix_to_quat, matrix_to_rpy, rpy_to_matrix
from stack.localization.geodesy import LocalTangentPlane
from stack.localization.measurements import GnssFix, ImuMeasurement, Measurement, OdometryMeasurement


class SimSensorsConfig(BaseModel):
    """Rates and error models of the simulated IMU, wheel odometry and GNSS."""

    model_config = ConfigDict(extra="forbid")

    gravity: float = Field(9.80665, ge=0.0, le=20.0, description="m/s^2 in the specific force")
    imu_rate: float = Field(50.0, gt=0.0, le=1000.0, description="IMU rate (Hz)")
    gyro_noise: float = Field(0.005, ge=0.0, le=1.0, description="gyro white noise sigma (rad/s)")
    gyro_bias: float = Field(0.002, ge=0.0, le=1.0, description="sigma of the constant gyro bias (rad/s)")
    accel_noise: float = Field(0.05, ge=0.0, le=5.0, description="accelerometer white noise sigma (m/s^2)")
    accel_bias: float = Field(
        0.03, ge=0.0, le=5.0, description="sigma of the constant accelerometer bias (m/s^2)"
    )
    tilt_noise: float = Field(0.005, ge=0.0, le=1.0, description="roll/pitch orientation noise sigma (rad)")
    yaw_noise: float = Field(0.01, ge=0.0, le=1.0, description="yaw orientation white noise sigma (rad)")
    yaw_bias: float = Field(
        0.02, ge=0.0, le=1.0, description="sigma of the constant yaw (heading) bias (rad)"
    )
    odom_rate: float = Field(20.0, gt=0.0, le=1000.0, description="wheel odometry rate (Hz)")
    odom_speed_noise: float = Field(0.02, ge=0.0, le=1.0, description="forward speed noise sigma (m/s)")
    slip: float = Field(
        0.03, ge=0.0, le=0.5, description="mean longitudinal slip: wheels over-read v by this"
    )
    slip_sigma: float = Field(0.01, ge=0.0, le=0.5, description="per-run sigma of the slip")
    odom_yaw_rate_scale: float = Field(
        0.1, ge=0.0, le=1.0, description="skid-steer yaw-rate over-read factor"
    )
    odom_yaw_rate_noise: float = Field(0.02, ge=0.0, le=1.0, description="wheel yaw-rate noise sigma (rad/s)")
    gnss_rate: float = Field(5.0, gt=0.0, le=100.0, description="GNSS rate (Hz)")
    gnss_sigma: float = Field(0.3, ge=0.0, le=20.0, description="horizontal GNSS noise sigma per axis (m)")
    gnss_sigma_up: float = Field(0.6, ge=0.0, le=50.0, description="vertical GNSS noise sigma (m)")
    datum: tuple[float, float, float] = Field(
        (48.7133, 2.2089, 160.0), description="lat (deg), lon (deg), alt (m) of the odom origin"
    )


class SimulatedSensors:
    """Turns a stream of ground-truth states (``frame`` odom = ENU at ``config.datum``) into sensor data."""

    def __init__(self, config: SimSensorsConfig | None = None, *, seed: int = 0) -> None:
        self.config = config or SimSensorsConfig()
        self.rng = np.random.default_rng(seed)
        c = self.config
        self.gyro_bias = self.rng.normal(0.0, c.gyro_bias, 3)
        self.accel_bias = self.rng.normal(0.0, c.accel_bias, 3)
        self.yaw_bias = float(self.rng.normal(0.0, c.yaw_bias))
        self.slip = float(c.slip + self.rng.normal(0.0, c.slip_sigma))
        self.plane = LocalTangentPlane(*c.datum)
        self._prev: tuple[float, np.ndarray, np.ndarray] | None = None  # t, position, world velocity
        self._next = {"imu": None, "odom": None, "gnss": None}

    def _due(self, name: str, t: float, rate: float) -> bool:
        nxt = self._next[name]
        if nxt is None or t >= nxt - 1e-9:
            self._next[name] = (t if nxt is None else nxt) + 1.0 / rate
            return True
        return False

    def observe(self, state: RobotState) -> list[tuple[str, Measurement]]:
        """Measurements due at ``state.t``: ``("imu", ImuMeasurement)``, ``("odom", ...)``, ``("gnss", ...)``.

        States should come at least as often as the IMU rate; accelerations are finite differences.
        """
        c, rng, t = self.config, self.rng, state.t
        p = np.array([state.pose.x, state.pose.y, state.pose.z])
        R = state.pose.rotation()
        vel = R @ np.array([state.v, 0.0, 0.0])
        acc = np.zeros(3)
        if self._prev is not None and t > self._prev[0]:
            dt = t - self._prev[0]
            vel = (p - self._prev[1]) / dt
            acc = (vel - self._prev[2]) / dt if self._prev[2] is not None else acc
        first = self._prev is None
        self._prev = (t, p, None if first else vel)
        out: list[tuple[str, Measurement]] = []
        if self._due("imu", t, c.imu_rate):
            out.append(("imu", self._imu(state, R, acc)))
        if self._due("odom", t, c.odom_rate):
            v = state.v * (1.0 + self.slip) + rng.normal(0.0, c.odom_speed_noise)
            w = state.omega * (1.0 + c.odom_yaw_rate_scale) + rng.normal(0.0, c.odom_yaw_rate_noise)
            var = np.diag([c.odom_speed_noise**2 + (0.05 * state.v) ** 2, 1e-4, 1e-4, 1e-2, 1e-2, 0.05])
            out.append(("odom", OdometryMeasurement(t, None, np.array([v, 0, 0, 0, 0, w]), twist_cov=var)))
        if self._due("gnss", t, c.gnss_rate):
            enu = p + rng.normal(0.0, 1.0, 3) * [c.gnss_sigma, c.gnss_sigma, c.gnss_sigma_up]
            lat, lon, alt = self.plane.to_geodetic(enu)
            cov = np.diag([c.gnss_sigma**2, c.gnss_sigma**2, c.gnss_sigma_up**2])
            out.append(("gnss", GnssFix(t, float(lat), float(lon), float(alt), cov=cov, status=0)))
        return out

    def _imu(self, state: RobotState, R: np.ndarray, acc_world: np.ndarray) -> ImuMeasurement:
        c, rng = self.config, self.rng
        roll, pitch, yaw = matrix_to_rpy(R)
        noisy = rpy_to_matrix(
            roll + rng.normal(0.0, c.tilt_noise),
            pitch + rng.normal(0.0, c.tilt_noise),
            yaw + self.yaw_bias + rng.normal(0.0, c.yaw_noise),
        )
        # body rates: yaw rate about world z expressed in the body (roll/pitch rates neglected)
        w_body = R.T @ np.array([0.0, 0.0, state.omega])
        gyro = w_body + self.gyro_bias + rng.normal(0.0, c.gyro_noise, 3)
        specific = R.T @ (acc_world + np.array([0.0, 0.0, c.gravity]))
        accel = specific + self.accel_bias + rng.normal(0.0, c.accel_noise, 3)
        tilt2, yaw2 = c.tilt_noise**2 + 1e-6, c.yaw_noise**2 + c.yaw_bias**2 + 1e-6
        return ImuMeasurement(
            t=state.t,
            orientation=matrix_to_quat(noisy),
            angular_velocity=gyro,
            linear_acceleration=accel,
            orientation_cov=np.diag([tilt2, tilt2, yaw2]),
            angular_velocity_cov=np.eye(3) * (c.gyro_noise**2 + c.gyro_bias**2 + 1e-8),
            linear_acceleration_cov=np.eye(3) * (c.accel_noise**2 + c.accel_bias**2 + 1e-6),
            frame="base_link",
        )
