"""Shared types: transforms and the snapshots stages exchange."""

from stack.core.messages import (
    SOLID_CLASSES,
    CameraFrame,
    CameraIntrinsics,
    LidarScan,
    PointCloud,
    RobotState,
    SemanticClass,
    SparseDepthPoints,
    VelocityCommand,
)
from stack.core.transforms import (
    Pose2D,
    Pose3D,
    invert_transform,
    make_transform,
    matrix_to_rpy,
    rot_x,
    rot_y,
    rot_z,
    rpy_to_matrix,
    transform_points,
    wrap_angle,
)

__all__ = [
    "SOLID_CLASSES",
    "CameraFrame",
    "CameraIntrinsics",
    "LidarScan",
    "PointCloud",
    "Pose2D",
    "Pose3D",
    "RobotState",
    "SemanticClass",
    "SparseDepthPoints",
    "VelocityCommand",
    "invert_transform",
    "make_transform",
    "matrix_to_rpy",
    "rot_x",
    "rot_y",
    "rot_z",
    "rpy_to_matrix",
    "transform_points",
    "wrap_angle",
]
