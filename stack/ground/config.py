"""Configuration of the cloth simulation filter (field names follow the presets' ``ground.csf`` section)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

# The authors' rigidness tables (CSF ``Particle.h``): fraction of the height gap a particle moves per
# constraint, with the other end pinned (single) or movable too (double). Entry k is the closed form of
# k repeated 0.3 moves: single = 1 - 0.7**k, double = 0.5 * (1 - 0.4**k).
SINGLE_MOVE: tuple[float, ...] = (
    0.0, 0.3, 0.51, 0.657, 0.7599, 0.83193, 0.88235, 0.91765, 0.94235, 0.95965, 0.97175, 0.98023,
    0.98616, 0.99031, 0.99322,
)  # fmt: skip
DOUBLE_MOVE: tuple[float, ...] = (
    0.0, 0.3, 0.42, 0.468, 0.4872, 0.4949, 0.498, 0.4992, 0.4997, 0.4999, 0.4999, 0.5, 0.5, 0.5, 0.5,
)  # fmt: skip
MAX_RIGIDNESS = len(SINGLE_MOVE) - 1


class CSFConfig(BaseModel):
    """Parameters of :func:`stack.ground.cloth_simulation_filter` (Zhang et al. 2016, the authors' code)."""

    model_config = ConfigDict(extra="forbid")

    cloth_resolution: float = Field(
        0.5, ge=0.02, le=10.0, description="cloth particle spacing in metres (grid cell size)"
    )
    rigidness: int = Field(
        3,
        ge=1,
        le=MAX_RIGIDNESS,
        description="index into the authors' spring-displacement tables: 1 soft (follows relief), "
        "3 stiff (bridges it), up to 14 (the table's end)",
    )
    time_step: float = Field(0.65, gt=0.0, le=2.0, description="simulation time step (dimensionless)")
    iterations: int = Field(100, ge=1, le=2000, description="maximum number of simulation iterations")
    class_threshold: float = Field(
        0.05, gt=0.0, le=5.0, description="a point is ground when |z - cloth z| is below this, metres"
    )
    slope_smooth: bool = Field(
        False, description="the authors' bSloopSmooth post-processing: pin movable cloth regions on slopes"
    )
    slope_smooth_step: float = Field(
        0.3,
        gt=0.0,
        le=5.0,
        description="height step in metres below which slope smoothing joins two neighbouring particles "
        "(hard-coded 0.3 in the reference)",
    )
    stop_threshold: float = Field(
        0.005,
        ge=0.0,
        le=1.0,
        description="early stop once the largest displacement of a movable particle in one iteration is "
        "non-zero and below this, metres (the reference's 0.005)",
    )
    gravity_scaling: Literal["reference", "paper"] = Field(
        "reference",
        description="per-iteration gravity displacement: 'reference' = 0.2 * time_step**4, what the released "
        "CSF computes (with time_step 0.3 that is 0.0016 m, below stop_threshold: the cloth stops after one "
        "iteration as a flat sheet under the lowest point); 'paper' = 0.2 * time_step**2",
    )
    warm_start: bool = Field(
        False,
        description="start from the previous frame's cloth when the caller passes one: 20-40 % fewer "
        "iterations on a moving robot, but labels then differ from a cold start (the reference's result is "
        "sensitive to the cloth's history: 88-99 % agreement measured), and with the compiled solver it is "
        "not faster (a cold start's first iterations are free fall, done without the springs: 1.6 against "
        "1.5 ms on perf csf's sim scans); False ignores it (reference)",
    )
    warm_start_margin: float = Field(
        0.0,
        ge=0.0,
        le=10.0,
        description="a warm-started particle starts this far below the previous cloth, metres, so it rises "
        "onto the new terrain instead of being pinned above it",
    )
    adaptive: bool = Field(
        False,
        description="choose the cloth for each cloud from the terrain it shows (stack.ground.adaptive): the "
        "values above on flat ground, a soft cloth with slope smoothing (the adaptive_* values) on slopes "
        "and rolling terrain, where a stiff cloth hangs under the hills and marks them as obstacles",
    )
    adaptive_flat_roughness: float = Field(
        0.05,
        ge=0.0,
        le=2.0,
        description="terrain whose cell heights spread less than this about their plane (robust sigma, "
        "metres) is flat: the configured cloth is kept",
    )
    adaptive_flat_slope_deg: float = Field(
        1.0,
        ge=0.0,
        le=45.0,
        description="terrain whose plane tilts more than this (degrees) is not flat: over a 30 m map 1 deg "
        "is 0.5 m of relief, more than a cloth that barely moves (rigid, small time step) can follow",
    )
    adaptive_rigidness: int = Field(
        1, ge=1, le=MAX_RIGIDNESS, description="rigidness of the cloth on terrain that is not flat"
    )
    adaptive_time_step: float = Field(
        0.5,
        gt=0.0,
        le=2.0,
        description="least time step on terrain that is not flat (a larger configured one is kept): with "
        "the reference's gravity 0.3 moves the cloth 1.6 mm per iteration, below stop_threshold",
    )
    adaptive_slope_smooth_step: float = Field(
        0.15,
        gt=0.0,
        le=5.0,
        description="slope_smooth_step on terrain that is not flat: pins the cloth to slopes but, unlike "
        "the reference's 0.3 m, not into bushes and rocks whose edges rise more than this per particle",
    )
    footprint_check: Literal["off", "flag", "recover"] = Field(
        "flag",
        description="sanity check of each cloud's labels: points on the robot's footprint plus "
        "footprint_margin, at the level of its wheels (within the costmap's lethal height), that stand that "
        "high above the cloth mean the cloth missed the ground the robot stands on; 'flag' reports it "
        "(stage status, log), 'recover' also re-segments the cloud with a softer cloth and keeps the result "
        "that passes",
    )
    footprint_margin: float = Field(
        1.0, ge=0.0, le=10.0, description="metres around the footprint's rectangle that the check covers"
    )
    footprint_max_obstacle_fraction: float = Field(
        0.5,
        gt=0.0,
        le=1.0,
        description="the check fails when more than this fraction of the checked points is lethal (a tree "
        "or rock beside the robot holds a minority of them)",
    )
    footprint_min_points: int = Field(
        20, ge=1, le=100_000, description="fewer points in the checked area leave the check undecided"
    )
    max_particles: int = Field(
        20_000_000,
        ge=16,
        le=200_000_000,
        description="refuse clouds whose bounding box needs more cloth particles than this (crop first)",
    )

    @property
    def gravity_displacement(self) -> float:
        """Displacement added per iteration by gravity (0.2 as in the authors' code), metres."""
        power = 4 if self.gravity_scaling == "reference" else 2
        return 0.2 * self.time_step**power
