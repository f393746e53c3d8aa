"""Robot-centric elevation map (circular buffer; last observation wins, or per-cell Gaussian fusion with
sensor noise models), Nav2-convention costmaps (obstacle heights, optionally the terrain's slope) and the
mapping stage."""

from stack.mapping.config import CostmapConfig, ElevationMapConfig
from stack.mapping.costmap import (
    finalize_unknown,
    inflate,
    inflation_cost,
    lethal_distance_cells,
    level_costs,
    obstacle_costs,
)
from stack.mapping.elevation import LAYERS, ElevationMap, LayerName
from stack.mapping.fusion import confident_heights, kalman_fuse, spread_along_rays
from stack.mapping.global_map import GlobalHeightMap, MergeMode
from stack.mapping.noise import NoiseModel, PointNoise, lidar_range_sigma, mono_range_sigma, point_noise
from stack.mapping.pipeline import GroundFilter, MappingOutput, MappingPipeline
from stack.mapping.slope import slope_costs, slope_deg
from stack.mapping.visibility import (
    DepthView,
    clear_seen_through,
    contradicted,
    free_space_evidence,
    ground_hidden,
)

__all__ = [
    "LAYERS",
    "CostmapConfig",
    "DepthView",
    "ElevationMap",
    "ElevationMapConfig",
    "GlobalHeightMap",
    "GroundFilter",
    "LayerName",
    "MappingOutput",
    "MappingPipeline",
    "MergeMode",
    "NoiseModel",
    "PointNoise",
    "clear_seen_through",
    "confident_heights",
    "free_space_evidence",
    "kalman_fuse",
    "lidar_range_sigma",
    "mono_range_sigma",
    "point_noise",
    "spread_along_rays",
    "ground_hidden",
    "contradicted",
    "finalize_unknown",
    "inflate",
    "inflation_cost",
    "lethal_distance_cells",
    "level_costs",
    "obstacle_costs",
    "slope_costs",
    "slope_deg",
]
