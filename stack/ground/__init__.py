"""Ground segmentation: the cloth simulation filter (Zhang et al. 2016) in the authors' particle order, and
its terrain-adaptive use with a check of the ground under the robot."""

from __future__ import annotations

from stack.ground.adaptive import FootprintArea, GroundCheck, segment_ground
from stack.ground.cloth import ClothGrid
from stack.ground.config import CSFConfig
from stack.ground.csf import CSFResult, cloth_simulation_filter
from stack.ground.terrain import TerrainEstimate, estimate_terrain

__all__ = [
    "CSFConfig",
    "CSFResult",
    "ClothGrid",
    "FootprintArea",
    "GroundCheck",
    "TerrainEstimate",
    "cloth_simulation_filter",
    "estimate_terrain",
    "segment_ground",
]
