"""navsat_transform-style conversion of GNSS fixes into the filter's world frame, and map -> odom."""

from __future__ import annotations

import logging

import numpy as np

from stack.core import Pose3D, rot_z, wrap_angle
from stack.localization.config import NavSatConfig
from stack.localization.geodesy import LocalTangentPlane
from stack.localization.measurements import GnssFix

log = logging.getLogger(__name__)


class NavSatTransform:
    """Maps fixes to the world frame: ENU at the datum, rotated so that the robot's ENU heading at the
    first fix matches its world-frame yaw, and shifted so that the first fix lands on the robot's world
    position."""

    def __init__(self, config: NavSatConfig | None = None) -> None:
        self.config = config or NavSatConfig()
        self.plane: LocalTangentPlane | None = None
        self.R_world_enu = np.eye(3)
        self.t_world_enu = np.zeros(3)

    @property
    def initialized(self) -> bool:
        return self.plane is not None

    def initialize(
        self, fix: GnssFix, world_position: np.ndarray, world_yaw: float, heading_enu: float
    ) -> None:
        """Fix the transform from the first fix, the robot's world position/yaw then and its ENU heading (rad,
        CCW from east; declination and yaw offset are added here). With a configured datum the world frame is
        ENU at the datum (rotated by ``datum_yaw``) and the arguments other than ``fix`` are unused."""
        if self.config.datum is not None:  # the world frame is anchored at the datum: no alignment needed
            self.plane = LocalTangentPlane(*self.config.datum)
            self.R_world_enu = rot_z(-self.config.datum_yaw)
            self.t_world_enu = np.zeros(3)
            return
        datum = (fix.latitude, fix.longitude, fix.altitude)
        self.plane = LocalTangentPlane(*datum)
        heading = heading_enu + self.config.magnetic_declination + self.config.yaw_offset
        self.R_world_enu = rot_z(float(wrap_angle(world_yaw - heading)))
        enu = self.plane.to_enu(fix.latitude, fix.longitude, fix.altitude)
        self.t_world_enu = np.asarray(world_position, dtype=float) - self.R_world_enu @ enu
        log.info("navsat datum %s, world<-ENU yaw %.3f rad", datum, world_yaw - heading)

    def enu(self, fix: GnssFix) -> np.ndarray:
        """(3,) east, north, up of a fix relative to the datum."""
        assert self.plane is not None, "NavSatTransform.initialize first"
        return self.plane.to_enu(fix.latitude, fix.longitude, fix.altitude)

    def to_world(self, fix: GnssFix) -> np.ndarray:
        """(3,) position of a fix in the world frame (z = 0 with ``zero_altitude``)."""
        p = self.R_world_enu @ self.enu(fix) + self.t_world_enu
        if self.config.zero_altitude:
            p[2] = 0.0
        return p

    def cov_to_world(self, cov: np.ndarray) -> np.ndarray:
        """Rotate a (3, 3) ENU covariance into the world frame."""
        return self.R_world_enu @ cov @ self.R_world_enu.T

    def world_to_enu(self, xyz: np.ndarray) -> np.ndarray:
        """(N, 3) or (3,) world-frame points -> ENU at the datum."""
        return (np.asarray(xyz, dtype=float) - self.t_world_enu) @ self.R_world_enu

    def world_to_geodetic(self, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World-frame points -> latitude, longitude (deg), altitude (m)."""
        assert self.plane is not None, "NavSatTransform.initialize first"
        return self.plane.to_geodetic(self.world_to_enu(xyz))


def map_to_odom(map_pose: Pose3D, odom_pose: Pose3D) -> Pose3D:
    """map -> odom from the same base_link estimated by the map-frame and odom-frame filters:
    T_map_odom = T_map_base * T_odom_base^-1."""
    return Pose3D.from_matrix(map_pose.matrix() @ np.linalg.inv(odom_pose.matrix()))
