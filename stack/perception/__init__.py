"""3D perception: LiDAR and monocular paths, both producing a metric point cloud in the odom frame."""

from __future__ import annotations

from stack.perception.lidar import LidarPerception, LidarPerceptionConfig, voxel_downsample
from stack.perception.mono import (
    AffineFit,
    DepthAnythingOnnx,
    DepthAnythingV2,
    DepthModel,
    DepthModelNotFoundError,
    MonoPerception,
    MonoPerceptionConfig,
    ScaleShiftEMA,
    SimulatedDepthConfig,
    SimulatedDepthModel,
    VinsSimConfig,
    VinsSimulatedSource,
    backproject,
    build_depth_model,
    edge_mask,
    external_points,
    fit_scale_shift,
    stcd_points,
)

__all__ = [
    "AffineFit",
    "DepthAnythingOnnx",
    "DepthAnythingV2",
    "DepthModel",
    "DepthModelNotFoundError",
    "LidarPerception",
    "LidarPerceptionConfig",
    "MonoPerception",
    "MonoPerceptionConfig",
    "ScaleShiftEMA",
    "SimulatedDepthConfig",
    "SimulatedDepthModel",
    "VinsSimConfig",
    "VinsSimulatedSource",
    "backproject",
    "build_depth_model",
    "edge_mask",
    "external_points",
    "fit_scale_shift",
    "stcd_points",
    "voxel_downsample",
]
