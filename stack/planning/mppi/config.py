"""``MPPIConfig``: every tunable of the sampling-based MPC local planner (``planning.mppi``).

Names and defaults follow Nav2's ``nav2_mppi_controller`` (its documented defaults: 2000 samples x 56 steps
of 0.05 s, temperature 0.3, gamma 0.015, the critics' weights, powers and thresholds). The limits are
this robot's instead of Nav2's 0.5 m/s example robot: the real-params speed cap 1.5 m/s, the vehicle's own
yaw-rate and acceleration limits (1 rad/s, 2 m/s^2, 2 rad/s^2: the rollouts must be drivable, so not the
TEB presets' 2 rad/s), reverse at Nav2's -0.35 m/s, and the speed noise scaled with them. The path-point
offsets keep Nav2's meaning because the path is resampled at Nav2's usual 5 cm costmap resolution
(``path_spacing``).
"""

from __future__ import annotations

from typing import Self

from pydantic import BaseModel, ConfigDict, Field, model_validator


class MPPIConfig(BaseModel):
    """Model Predictive Path Integral controller settings (Williams et al.; Nav2's MPPI controller)."""

    model_config = ConfigDict(extra="forbid")

    # Sampling and optimisation.
    batch_size: int = Field(2000, ge=1, le=20000, description="noisy control sequences sampled per iteration")
    time_steps: int = Field(56, ge=2, le=400, description="steps of each control sequence (the horizon)")
    model_dt: float = Field(0.05, gt=0.0, le=1.0, description="s per step of the sequences and rollouts")
    iteration_count: int = Field(1, ge=1, le=20, description="sample / score / update iterations per cycle")
    temperature: float = Field(
        0.3, gt=0.0, le=100.0, description="softmax temperature lambda: lower follows the best sample closer"
    )
    gamma: float = Field(
        0.015,
        ge=0.0,
        le=10.0,
        description="weight of the control-cost term gamma / std^2 * u . (u_sample - u) added to each "
        "sample's cost before the softmax (the information-theoretic MPPI trade-off)",
    )
    vx_std: float = Field(
        0.4,
        gt=0.0,
        le=5.0,
        description="m/s, standard deviation of the speed noise (Nav2: 0.2 for its 0.5 m/s example robot; "
        "with 0.2 this 1.5 m/s robot levels off near 0.5 m/s, since the path critics reward only the "
        "progress some sample makes)",
    )
    wz_std: float = Field(0.4, gt=0.0, le=5.0, description="rad/s, standard deviation of the yaw-rate noise")
    seed: int = Field(0, ge=0, le=2**32 - 1, description="seed of the noise generator (reset re-seeds)")
    retry_attempt_limit: int = Field(
        1,
        ge=0,
        le=10,
        description="when every sample collides, reset the sequence and optimise again this many times "
        "before the cycle fails",
    )
    shift_control_sequence: bool = Field(
        True, description="warm start: shift the previous optimal sequence by the time elapsed since it"
    )
    # Kinematic limits (skid-steer / differential drive).
    vx_max: float = Field(1.5, gt=0.0, le=10.0, description="m/s, forward speed limit")
    vx_min: float = Field(
        -0.35,
        ge=-5.0,
        le=0.0,
        description="m/s, reverse speed limit (<= 0; 0: forward only). Nav2's default: reversing lets the "
        "robot back out of a passage it cannot turn in (the prefer-forward critic keeps it rare)",
    )
    wz_max: float = Field(
        1.0, gt=0.0, le=5.0, description="rad/s, yaw-rate limit (both directions; the robot's 1.0)"
    )
    ax_max: float = Field(
        2.0, gt=0.0, le=20.0, description="m/s^2, acceleration limit (speeding up; the robot's 2.0)"
    )
    ax_min: float = Field(
        -2.0, ge=-20.0, lt=0.0, description="m/s^2, deceleration limit (slowing down; the robot's 2.0)"
    )
    az_max: float = Field(
        2.0, gt=0.0, le=20.0, description="rad/s^2, yaw acceleration limit (the robot's 2.0)"
    )
    # Smoothing of the optimal sequence.
    smoothing: bool = Field(
        True, description="Savitzky-Golay filter on the optimal sequence after each cycle"
    )
    smoothing_window: int = Field(
        9, ge=3, le=31, description="Savitzky-Golay window (odd number of steps; earlier commands pad it)"
    )
    smoothing_order: int = Field(2, ge=1, le=6, description="Savitzky-Golay polynomial order (< window)")
    # Path handling.
    prune_distance: float = Field(
        5.0,
        gt=0.0,
        le=50.0,
        description="m of the global plan ahead of its closest point kept for the critics (at least the "
        "horizon: vx_max x time_steps x model_dt)",
    )
    path_spacing: float = Field(
        0.05, ge=0.01, le=1.0, description="m between the resampled path points the path critics use"
    )
    # Constraint critic.
    constraint_weight: float = Field(
        4.0, ge=0.0, le=1e4, description="ConstraintCritic: weight on the sampled speed beyond the limits"
    )
    constraint_power: int = Field(1, ge=1, le=4, description="ConstraintCritic power")
    # Cost (obstacle) critic.
    cost_weight: float = Field(
        3.81, ge=0.0, le=1e4, description="CostCritic weight (divided by 254: the cost's own scale)"
    )
    cost_power: int = Field(1, ge=1, le=4, description="CostCritic power")
    consider_footprint: bool = Field(
        True,
        description="CostCritic: check the footprint outline wherever the centre cell's cost reaches the "
        "cost at the circumscribed radius (a lethal cell under it is a collision); off: the centre point "
        "only, and an inscribed centre cost is a collision",
    )
    critical_cost: float = Field(
        300.0, ge=0.0, le=1e6, description="CostCritic: added per pose whose centre cost is 253 or more"
    )
    collision_cost: float = Field(
        1e6, ge=0.0, le=1e9, description="CostCritic: the whole score of a colliding trajectory"
    )
    near_goal_distance: float = Field(
        0.5,
        ge=0.0,
        le=10.0,
        description="m; within it of the goal the graded costs stop repelling (goals may lie near obstacles)",
    )
    cost_trajectory_point_step: int = Field(
        2, ge=1, le=20, description="CostCritic: every n-th trajectory point is scored"
    )
    clear_footprint: bool = Field(
        True,
        description="Nav2's footprint clearing: the lethal cells under the robot's current footprint count "
        "as inscribed for the cycle (the robot stands there: artefacts and coarse cells shared with an "
        "obstacle beside it would otherwise hold it); cells it does not cover yet are still checked",
    )
    escape_guard: bool = Field(
        True,
        description="with clear_footprint: a trajectory that takes a cleared lethal cell deeper into the "
        "footprint than it lies now is a collision (the robot may back out, turn away or slide along the "
        "obstacle, never creep into it); off: Nav2's clearing alone",
    )
    footprint_padding: float = Field(
        0.0,
        ge=0.0,
        le=1.0,
        description="m added outwards to the footprint's vertices on x and y for the cost critic (Nav2's "
        "footprint_padding)",
    )
    cell_padding: float = Field(
        1.0,
        ge=0.0,
        le=3.0,
        description="CostCritic: local costmap cells added outwards to the footprint (on x and y, after "
        "footprint_padding): a lethal cell only says that an obstacle point above the lethal height fell in "
        "it; the obstacle reaches further, into the free cell beside it and by its lower rim, which the "
        "wheels still hit, so an outline that merely stops short of lethal cells can touch the obstacle. "
        "Where the padding blocks a passage the bare footprint fits, the bare footprint is checked "
        "(clearance_fallback, clearance_stall_cycles); 0: Nav2's check of the bare outline",
    )
    clearance_fallback: bool = Field(
        True,
        description="CostCritic: when no sample is collision-free with the cell padding, the cycle is "
        "planned again with the bare footprint, which then stays until the robot has driven on "
        "(clearance_restore_cycles), as the global planner falls back to the plain costmap; off: such a "
        "cycle fails",
    )
    close_quarters_speed: float = Field(
        0.3,
        ge=0.0,
        le=10.0,
        description="CostCritic: below this speed (m/s) the robot may work close to obstacles: a lethal cell "
        "in the cell padding's margin may come nearer, up to the bare footprint (escape_guard), and a cycle "
        "with no sample free at the padding is planned on the bare footprint (clearance_fallback). Faster, "
        "neither: a cell in the margin may not come nearer, and such a cycle fails, so the robot brakes "
        "before it comes closer (at speed the robot would slide along the obstacle)",
    )
    clearance_stall_cycles: int | None = Field(
        24,
        ge=2,
        le=1000,
        description="CostCritic: planned cycles whose poses all stay within clearance_stall_dist and "
        "clearance_stall_yaw of the first after which the bare footprint is checked (before a passage the "
        "padded footprint does not fit, samples that stop short stay free, so nothing fails); None: never",
    )
    clearance_stall_dist: float = Field(0.15, ge=0.0, le=5.0, description="m; see clearance_stall_cycles")
    clearance_stall_yaw: float = Field(0.2, ge=0.0, le=3.2, description="rad; see clearance_stall_cycles")
    clearance_restore_cycles: int = Field(
        24,
        ge=1,
        le=1000,
        description="consecutive cycles commanding motion (over a tenth of a speed limit) before the cell "
        "padding is checked again",
    )
    unknown_cost: int = Field(
        0,
        ge=0,
        le=254,
        description="CostCritic: the cost an unknown (255) or off-map cell counts as: 0 free (the global "
        "planner drives through unknown space), 1-252 graded, 253 critical, 254 a collision",
    )
    # Goal critics.
    goal_weight: float = Field(5.0, ge=0.0, le=1e4, description="GoalCritic weight (mean distance to goal)")
    goal_power: int = Field(1, ge=1, le=4, description="GoalCritic power")
    goal_threshold: float = Field(
        1.4, ge=0.0, le=20.0, description="m; GoalCritic applies within this of the goal"
    )
    goal_angle_weight: float = Field(
        3.0, ge=0.0, le=1e4, description="GoalAngleCritic weight (mean |yaw - goal yaw|)"
    )
    goal_angle_power: int = Field(1, ge=1, le=4, description="GoalAngleCritic power")
    goal_angle_threshold: float = Field(
        0.5, ge=0.0, le=20.0, description="m; GoalAngleCritic applies within this of the goal"
    )
    # Forward preference.
    prefer_forward_weight: float = Field(
        5.0, ge=0.0, le=1e4, description="PreferForwardCritic weight (reverse distance)"
    )
    prefer_forward_power: int = Field(1, ge=1, le=4, description="PreferForwardCritic power")
    prefer_forward_threshold: float = Field(
        0.5, ge=0.0, le=20.0, description="m; PreferForwardCritic applies farther than this from the goal"
    )
    # Path critics.
    path_align_weight: float = Field(
        10.0, ge=0.0, le=1e4, description="PathAlignCritic weight (mean distance to the path by arc length)"
    )
    path_align_power: int = Field(1, ge=1, le=4, description="PathAlignCritic power")
    path_align_threshold: float = Field(
        0.5, ge=0.0, le=20.0, description="m; PathAlignCritic applies farther than this from the goal"
    )
    path_align_offset_from_furthest: int = Field(
        20,
        ge=0,
        le=1000,
        description="PathAlignCritic applies once the furthest path point the samples reach is this many "
        "path points ahead (no awkward initial alignment)",
    )
    path_align_trajectory_point_step: int = Field(
        4, ge=1, le=20, description="PathAlignCritic: every n-th trajectory point is compared"
    )
    path_align_max_path_occupancy_ratio: float = Field(
        0.07,
        ge=0.0,
        le=1.0,
        description="PathAlignCritic is skipped when more than this fraction of the reached path points "
        "lies in collision (let the cost critic lead around an obstacle on the path)",
    )
    path_follow_weight: float = Field(
        5.0, ge=0.0, le=1e4, description="PathFollowCritic weight (end point to a path point ahead)"
    )
    path_follow_power: int = Field(1, ge=1, le=4, description="PathFollowCritic power")
    path_follow_threshold: float = Field(
        1.4, ge=0.0, le=20.0, description="m; PathFollowCritic applies farther than this from the goal"
    )
    path_follow_offset_from_furthest: int = Field(
        6, ge=0, le=1000, description="PathFollowCritic: path points beyond the furthest reached one"
    )
    path_angle_weight: float = Field(
        2.0, ge=0.0, le=1e4, description="PathAngleCritic weight (mean heading error to a path point)"
    )
    path_angle_power: int = Field(1, ge=1, le=4, description="PathAngleCritic power")
    path_angle_threshold: float = Field(
        0.5, ge=0.0, le=20.0, description="m; PathAngleCritic applies farther than this from the goal"
    )
    path_angle_offset_from_furthest: int = Field(
        4, ge=0, le=1000, description="PathAngleCritic: path points beyond the furthest reached one"
    )
    path_angle_max_angle_to_furthest: float = Field(
        0.785398,
        ge=0.0,
        le=3.2,
        description="rad; PathAngleCritic applies only while the robot's heading is off the bearing to "
        "that path point by more than this",
    )

    @model_validator(mode="after")
    def _check(self) -> Self:
        if self.smoothing_window % 2 == 0:
            raise ValueError("smoothing_window must be odd")
        if self.smoothing_order >= self.smoothing_window:
            raise ValueError("smoothing_order must be below smoothing_window")
        return self
