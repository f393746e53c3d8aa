"""Configs of the elevation map and the costmaps (keys ``mapping.elevation.*`` and ``mapping.costmap.*``)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from stack.mapping.vegetation import VegetationConfig


class ElevationMapConfig(BaseModel):
    """Robot-centric elevation map: a square of ``length`` metres at ``resolution`` (paper: 30 m; 0.15 m
    sim-tuned, 0.5 m real-params). Changing ``length`` or ``resolution`` rebuilds the map (memory is lost)."""

    model_config = ConfigDict(extra="forbid")

    length: float = Field(30.0, ge=1.0, le=200.0, description="side of the square map (m)")
    resolution: float = Field(0.15, ge=0.02, le=5.0, description="cell size (m)")
    min_points_per_cell: int = Field(
        1,
        ge=1,
        le=1000,
        description="a scan updates a cell only when at least this many of its points fall in it",
    )
    max_obstacle_height: float | None = Field(
        None,
        ge=0.0,
        le=100.0,
        description="points higher than this above the cloth are ignored (overhangs the robot passes under); "
        "None keeps every point, as the paper does (m)",
    )
    overhang_clearance: float | None = Field(
        None,
        ge=0.0,
        le=10.0,
        description="points of a LiDAR cloud higher than the robot's body_height plus this above the cloth "
        "are ignored in cells where the ground shows (a point below the lowest costmap threshold): a crown "
        "whose lowest branches clear the body by more than this is driven under; a cell where only high "
        "points show (a wall or a tall rock whose foot is hidden) keeps them. Camera clouds keep every "
        "point: their depth error lifts a low crown's branches above the limit (with it on, the monocular "
        "robot brushed low crowns in 4 of 90 paper-world runs). None keeps every point (m)",
    )
    camera_confirm_updates: int = Field(
        3,
        ge=1,
        le=20,
        description="a camera (mono) cloud's obstacle cell enters the costmaps only once this many "
        "consecutive updates of the cell saw it at least as high as the lowest costmap threshold (before: "
        "unknown); a monocular depth error moves with the camera, an obstacle does not. LiDAR clouds: 1",
    )
    lidar_clear_updates: int = Field(
        1,
        ge=1,
        le=20,
        description="a LiDAR cloud lowers a stored obstacle cell (at least the lowest costmap threshold "
        "high) only once this many consecutive updates of the cell saw it lower; a higher observation "
        "marks at once. 1 overwrites on every observation (the paper). Sparse returns from a thin "
        "obstacle edge (a fir's lowest branches several metres away) hit a cell in one scan and miss it "
        "in the next, so with 1 a passage there opens and closes every few scans and the global plan "
        "flips with it. Camera clouds: see camera_confirm_updates",
    )
    camera_drop_blind_points: bool = Field(
        True,
        description="a camera cloud's points below the camera's height over ground the camera cannot see "
        "(the blind zone in front of the robot, stack.mapping.visibility.ground_hidden) do not update the "
        "map: there they are mostly depth errors of the bottom image rows (phantoms that stop the robot and "
        "are never re-observed); a low obstacle first seen only there is missed. Points at or above the "
        "camera's height still count; cells keep their memory. No effect on LiDAR",
    )
    clear_seen_through: bool = Field(
        True,
        description="a camera cloud's depth image clears stored obstacles it sees through (cells it did not "
        "update; see stack.mapping.visibility); no effect on LiDAR clouds",
    )
    footprint_clearing: Literal["off", "camera", "all"] = Field(
        "camera",
        description="before each update of a camera cloud ('camera') or of every cloud ('all', Nav2's "
        "footprint_clearing_enabled), cells that the robot's footprint overlaps at the cloud's pose lose "
        "their stored obstacle (height 0, streak 0): the robot stands there without colliding, "
        "so the memory there is a perception error, typically a camera phantom that entered the blind zone "
        "where no view can clear it. The cloud's own points still mark the cell afterwards. 'camera' by "
        "default: a LiDAR sees around the robot, and at coarse cells a cell the footprint overlaps may "
        "hold a real obstacle just outside it",
    )
    fusion: Literal["overwrite", "gaussian"] = Field(
        "overwrite",
        description="how a scan enters the map: 'overwrite' = an observed cell takes the scan's values (the "
        "paper; the streak and confirmation counters above apply); 'gaussian' = each cell holds a height "
        "estimate with a variance, fused over scans from a per-point sensor noise model "
        "(stack.mapping.fusion); the camera confirmation and LiDAR clearing counters are then not used",
    )
    lidar_range_sigma: float = Field(
        0.03, gt=0.0, le=1.0, description="gaussian: LiDAR range noise, one sigma along the ray (m)"
    )
    camera_inverse_depth_sigma: float = Field(
        0.005,
        gt=0.0,
        le=1.0,
        description="gaussian: inverse-depth sigma of a camera cloud whose perception reports none "
        "(info 'inv_depth_sigma'); range sigma = depth^2 x this (1/m)",
    )
    height_sigma_min: float = Field(
        0.03,
        gt=0.0,
        le=1.0,
        description="gaussian: floor of a point's height sigma (the cloth's own error, the cell's "
        "extent) (m)",
    )
    mahalanobis_bound: float = Field(
        3.0,
        gt=0.0,
        le=100.0,
        description="gaussian: an observation farther than this many sigmas (of stored + observation "
        "variance) from a cell's estimate replaces it (a moved or removed obstacle); nearer ones are fused",
    )
    spread_sigmas: float = Field(
        2.0,
        ge=0.0,
        le=5.0,
        description="gaussian: a point's evidence spreads over the cells its range interval +- this many "
        "range sigmas crosses (horizontally along the ray), weighted by the Gaussian mass in each "
        "(points surer than half a cell are not spread); 0: the point's own cell only",
    )
    free_sigma: float = Field(
        0.05,
        gt=0.0,
        le=5.0,
        description="gaussian: height sigma of a certain free-space observation (a depth ray that surely "
        "passed the cell's column); less certain rays weigh less (m)",
    )
    confidence_k: float = Field(
        1.0,
        ge=0.0,
        le=5.0,
        description="gaussian: the costmaps see a cell's height minus this many sigmas (a cell is lethal "
        "only when it is that sure to reach the threshold)",
    )
    max_sigma: float = Field(
        0.3,
        gt=0.0,
        le=10.0,
        description="gaussian: cells whose height sigma exceeds this are unknown to the costmaps (m)",
    )


class CostmapConfig(BaseModel):
    """Costmap generation from the obstacle-height layer, in Nav2's value convention.

    ``thresholds`` (strictly increasing, m): a cell whose obstacle height reaches the highest one is
    lethal (254); reaching the k-th of K thresholds (k < K) gives the graded cost ``round(252 * k / K)``;
    below the first it is free (0); unobserved cells are unknown (255). Lethal cells are inflated with Nav2's
    inflation-layer formula: 253 within the robot's inscribed radius (``RobotModel.inscribed_radius``, derived
    from the footprint), then ``int(252 * exp(-cost_scaling_factor * (d - inscribed_radius)))`` up to
    ``inflation_radius``, 0 beyond.
    """

    model_config = ConfigDict(extra="forbid")

    thresholds: list[float] = Field(
        default_factory=lambda: [0.30],
        min_length=1,
        max_length=8,
        description="obstacle-height thresholds (m, strictly increasing, each in [0, 10]); last = lethal",
    )
    inflation_radius: float | None = Field(
        None,
        ge=0.0,
        le=10.0,
        description="cells within this distance of a lethal cell are inflated (m); None: the robot's "
        "inscribed radius (pure robot-radius inflation); larger adds the exponential decay band",
    )
    cost_scaling_factor: float = Field(
        3.0, ge=0.0, le=100.0, description="Nav2 exponential decay rate beyond the inscribed radius (1/m)"
    )
    slope_cost: bool = Field(
        False,
        description="add the terrain's slope (from the ground-height layer's gradient): steeper than the "
        "robot's max_slope_deg lethal (in the global costmap too), gentler slopes cost slope_max_cost x "
        "slope / max_slope_deg in the local costmap",
    )
    slope_max_cost: int = Field(
        200, ge=0, le=252, description="cost of a slope at the robot's max_slope_deg (see slope_cost)"
    )
    vegetation_cost: int | None = Field(
        None,
        ge=0,
        le=252,
        description="cost of an obstacle cell classified as traversable vegetation (high grass; see "
        "stack.mapping.vegetation), in the local and the global costmap, instead of its height's cost; "
        "None: off, every obstacle is costed by its height",
    )
    vegetation: VegetationConfig = Field(
        default_factory=VegetationConfig, description="the vegetation classifier (see vegetation_cost)"
    )
    inflate_unknown: bool = Field(
        False,
        description="Nav2 inflate_unknown: decay costs (> 0) also overwrite unknown cells, not only 253",
    )
    unknown_cost: int = Field(
        255,
        ge=0,
        le=255,
        description="value written for cells still unknown after inflation (255 Nav2, 0 free)",
    )
    uncertain_near_lethal: bool = Field(
        True,
        description="with mapping.elevation.fusion 'gaussian': in the local costmap, cells unknown because "
        "their estimate is too uncertain (max_sigma) are lethal within the robot's stopping distance "
        "(max_vel_forward^2 / (2 max_acc_linear)) plus one footprint length of it (the local planner treats "
        "unknown as free); never-observed cells and the global costmap keep unknown. No effect with "
        "'overwrite'",
    )
    global_length: float = Field(
        100.0,
        ge=10.0,
        le=1000.0,
        description="side of the global costmap (m), fixed in odom around the start",
    )
    global_merge: Literal["overwrite", "max"] = Field(
        "overwrite",
        description="how the local map updates the global one: 'overwrite' = every known local cell "
        "replaces the global cell (a lethal cell persists while unobserved and clears when re-observed free, "
        "as in the elevation map); 'max' = the global keeps the highest obstacle ever seen (lethal forever)",
    )

    @field_validator("thresholds")
    @classmethod
    def _increasing(cls, v: list[float]) -> list[float]:
        if any(not (0.0 <= x <= 10.0) for x in v):
            raise ValueError("each threshold must lie in [0, 10] m")
        if any(b <= a for a, b in zip(v, v[1:], strict=False)):
            raise ValueError("thresholds must be strictly increasing")
        return v
