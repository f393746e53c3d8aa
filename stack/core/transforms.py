"""Rigid transforms: 2D poses, 3D poses and 4x4 matrices (REP-103: x forward, y left, z up)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation


def rot_x(a: float) -> np.ndarray:
    """Rotation matrix about +x by ``a`` radians."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation matrix about +y by ``a`` radians."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation matrix about +z by ``a`` radians."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _quat_product(
    p: tuple[float, float, float, float], q: tuple[float, float, float, float]
) -> tuple[float, float, float, float]:
    """Hamilton product ``p * q`` of (x, y, z, w) quaternions, in scipy's order of operations."""
    px, py, pz, pw = p
    qx, qy, qz, qw = q
    cx = py * qz - pz * qy
    cy = pz * qx - px * qz
    cz = px * qy - py * qx
    return (
        pw * qx + qw * px + cx,
        pw * qy + qw * py + cy,
        pw * qz + qw * pz + cz,
        pw * qw - px * qx - py * qy - pz * qz,
    )


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), the ROS fixed-axis roll-pitch-yaw convention (scipy's extrinsic
    ``xyz``).

    Scalar float arithmetic doing scipy's ``Rotation.from_euler("xyz", ...).as_matrix()`` operations in
    scipy's order (elementary quaternions composed left to right, then the quaternion's matrix), so the
    result is the same to the bit (tests/stack/core/test_transforms.py) at a tenth of the cost; non-finite
    angles go to scipy, which defines that case.
    """
    roll, pitch, yaw = float(roll), float(pitch), float(yaw)
    if not (math.isfinite(roll) and math.isfinite(pitch) and math.isfinite(yaw)):
        return Rotation.from_euler("xyz", (roll, pitch, yaw)).as_matrix()
    q = _quat_product(
        (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)),
        _quat_product(
            (0.0, math.sin(pitch / 2), 0.0, math.cos(pitch / 2)),
            (math.sin(roll / 2), 0.0, 0.0, math.cos(roll / 2)),
        ),
    )
    x, y, z, w = q
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return np.array(
        [
            [x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw)],
            [2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw)],
            [2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2],
        ]
    )


def matrix_to_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """Inverse of :func:`rpy_to_matrix` (pitch in [-pi/2, pi/2]). ``R`` must be a rotation matrix (it is
    not re-orthonormalised)."""
    roll, pitch, yaw = Rotation.from_matrix(R, assume_valid=True).as_euler("xyz")
    return float(roll), float(pitch), float(yaw)


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """(4,) unit quaternion (x, y, z, w) of a rotation matrix, as scipy's
    ``Rotation.from_matrix(R, assume_valid=True).as_quat()`` computes it. ``R`` must be a rotation matrix
    (it is not re-orthonormalised; scipy without ``assume_valid`` only differs for matrices more than 1e-12
    from orthogonal).

    The same branch on the largest of the diagonal and the trace and the same float operations as scipy,
    in scalar floats, so the result is the same to the bit (tests/stack/core/test_transforms.py) at a
    fraction of the cost; a non-finite matrix goes to scipy.
    """
    m = np.asarray(R, dtype=float)
    rows = m.tolist()
    flat = rows[0] + rows[1] + rows[2]
    if not all(math.isfinite(v) for v in flat):
        return Rotation.from_matrix(m, assume_valid=True).as_quat()
    trace = rows[0][0] + rows[1][1] + rows[2][2]
    decision = (rows[0][0], rows[1][1], rows[2][2], trace)
    choice = max(range(4), key=lambda i: (decision[i], -i))  # numpy's argmax: the first largest
    q = [0.0, 0.0, 0.0, 0.0]
    if choice != 3:
        i = choice
        j = (i + 1) % 3
        k = (j + 1) % 3
        q[i] = 1 - trace + 2 * rows[i][i]
        q[j] = rows[j][i] + rows[i][j]
        q[k] = rows[k][i] + rows[i][k]
        q[3] = rows[k][j] - rows[j][k]
    else:
        q[0] = rows[2][1] - rows[1][2]
        q[1] = rows[0][2] - rows[2][0]
        q[2] = rows[1][0] - rows[0][1]
        q[3] = 1 + trace
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return np.array([q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm])


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """(3,) axis times angle (rad) of a rotation matrix: the SO(3) logarithm, as scipy's
    ``Rotation.from_matrix(R).as_rotvec()`` computes it (bit for bit, in scalar floats)."""
    x, y, z, w = matrix_to_quat(R).tolist()
    if not math.isfinite(w):
        return Rotation.from_matrix(R, assume_valid=True).as_rotvec()
    if w < 0:  # the quaternion with w >= 0: angle in [0, pi]
        x, y, z, w = -x, -y, -z, -w
    angle = 2 * math.atan2(math.sqrt(x * x + y * y + z * z), w)
    if angle <= 1e-3:  # Taylor series of angle / sin(angle / 2)
        a2 = angle * angle
        scale = 2 + a2 / 12 + 7 * a2 * a2 / 2880
    else:
        scale = angle / math.sin(angle / 2)
    return np.array([scale * x, scale * y, scale * z])


def make_transform(R: np.ndarray, t: np.ndarray | tuple[float, float, float]) -> np.ndarray:
    """4x4 homogeneous transform from a 3x3 rotation and a translation."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.asarray(t, dtype=float)
    return T


def invert_transform(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 transform."""
    R = T[:3, :3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


def transform_points(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 transform to ``points`` (N, 3); keeps the input dtype."""
    pts = np.asarray(points)
    out = pts @ T[:3, :3].T.astype(pts.dtype, copy=False) + T[:3, 3].astype(pts.dtype, copy=False)
    return out


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle (or array of angles) to [-pi, pi)."""
    return (
        (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi
        if isinstance(a, np.ndarray)
        else ((a + np.pi) % (2.0 * np.pi) - np.pi)
    )


@dataclass(frozen=True)
class Pose2D:
    """Planar pose: position (m) and heading ``yaw`` (rad, CCW from +x)."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0

    def matrix(self) -> np.ndarray:
        """3x3 homogeneous matrix of the pose."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return np.array([[c, -s, self.x], [s, c, self.y], [0.0, 0.0, 1.0]])

    def compose(self, other: Pose2D) -> Pose2D:
        """``self * other``: ``other`` expressed in this pose's frame, returned in the parent frame."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return Pose2D(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            float(wrap_angle(self.yaw + other.yaw)),
        )

    def inverse(self) -> Pose2D:
        """The inverse transform."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return Pose2D(-c * self.x - s * self.y, s * self.x - c * self.y, float(wrap_angle(-self.yaw)))

    def transform_points(self, xy: np.ndarray) -> np.ndarray:
        """Map (N, 2) points from this pose's frame to the parent frame."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        R = np.array([[c, -s], [s, c]], dtype=float)
        return np.asarray(xy) @ R.T + np.array([self.x, self.y])

    def to_3d(self, z: float = 0.0) -> Pose3D:
        """Lift to a 3D pose with zero roll and pitch."""
        return Pose3D(self.x, self.y, z, 0.0, 0.0, self.yaw)


@dataclass(frozen=True)
class Pose3D:
    """Full 3D pose: position (m) and roll, pitch, yaw (rad), R = Rz(yaw) Ry(pitch) Rx(roll)."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0

    def rotation(self) -> np.ndarray:
        """3x3 rotation matrix."""
        return rpy_to_matrix(self.roll, self.pitch, self.yaw)

    def matrix(self) -> np.ndarray:
        """4x4 homogeneous matrix (child frame -> parent frame)."""
        return make_transform(self.rotation(), (self.x, self.y, self.z))

    @classmethod
    def from_matrix(cls, T: np.ndarray) -> Pose3D:
        """Pose of a 4x4 rigid transform."""
        r, p, y = matrix_to_rpy(T[:3, :3])
        return cls(float(T[0, 3]), float(T[1, 3]), float(T[2, 3]), r, p, y)

    def to_2d(self) -> Pose2D:
        """Project on the ground plane (x, y, yaw)."""
        return Pose2D(self.x, self.y, self.yaw)

    def compose(self, other: Pose3D) -> Pose3D:
        """``self * other``."""
        return Pose3D.from_matrix(self.matrix() @ other.matrix())
