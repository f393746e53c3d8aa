"""``TEBConfig``: every tunable of the Timed-Elastic-Band local planner (``planning.teb`` in the presets).

Names follow teb_local_planner so the paper's released values load unchanged. The footprint is the robot's
(``StackConfig.robot``), passed to the planner; the limits here may not exceed the robot's. The goal tolerance
and the recoveries are shared by every local planner (``planning.local``, :mod:`stack.planning.local`).
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class TEBConfig(BaseModel):
    """Timed-Elastic-Band planner settings (Rösmann et al.); weights multiply squared hinge penalties."""

    model_config = ConfigDict(extra="forbid")

    # Planning limits (at most the robot's: StackConfig refuses higher ones).
    max_vel_x: float = Field(1.5, gt=0.0, le=10.0, description="m/s, forward speed limit")
    max_vel_x_backwards: float = Field(
        0.0, ge=0.0, le=5.0, description="m/s, reverse speed limit (0: forward only)"
    )
    max_vel_theta: float = Field(2.0, gt=0.0, le=5.0, description="rad/s, yaw-rate limit")
    acc_lim_x: float = Field(4.0, gt=0.0, le=20.0, description="m/s^2, linear acceleration limit")
    acc_lim_theta: float = Field(1.5, gt=0.0, le=20.0, description="rad/s^2, angular acceleration limit")
    footprint_circles: int = Field(
        3,
        ge=1,
        le=8,
        description="circles along x covering the robot's footprint rectangle (obstacle distance model)",
    )
    # Goal and horizon.
    max_global_plan_lookahead_dist: float = Field(
        5.0, gt=0.0, le=30.0, description="m along the global plan to the local goal"
    )
    global_plan_viapoint_sep: float = Field(
        5.0, gt=0.0, le=50.0, description="m between via-points taken from the global plan"
    )
    free_goal_vel: bool = Field(False, description="leave the velocity at the local goal free (else zero)")
    force_reinit_new_goal_dist: float = Field(
        1.0,
        ge=0.0,
        le=10.0,
        description="m; a local goal that jumps further than this reinitialises the bands",
    )
    max_detour_factor: float | None = Field(
        2.0,
        ge=1.0,
        le=20.0,
        description="a warm-started band longer than this times the global plan's length to the local goal "
        "(+ max_detour_margin) is dropped and re-seeded from the plan: a band left behind by a moved local "
        "goal can loop past it and trap the optimiser (teb_local_planner's detour removal); None: keep",
    )
    max_detour_margin: float = Field(
        2.0, ge=0.0, le=50.0, description="m added to max_detour_factor x plan length (short local goals)"
    )
    # Band discretisation.
    dt_ref: float = Field(0.3, gt=0.01, le=2.0, description="s, desired time gap between poses")
    dt_hysteresis: float = Field(0.1, ge=0.0, le=1.0, description="s, resize only outside dt_ref +- this")
    min_samples: int = Field(3, ge=3, le=50, description="minimum number of poses in a band")
    max_samples: int = Field(60, ge=5, le=500, description="maximum number of poses in a band")
    # Obstacles.
    min_obstacle_dist: float = Field(1.0, ge=0.0, le=5.0, description="m, hard clearance footprint-obstacle")
    inflation_dist: float = Field(2.5, ge=0.0, le=10.0, description="m, soft clearance (weight_inflation)")
    costmap_obstacles_behind_robot_dist: float = Field(
        1.5, ge=0.0, le=20.0, description="m; lethal cells further behind the robot are ignored"
    )
    obstacle_window_margin: float = Field(
        3.0, ge=0.5, le=20.0, description="m of costmap kept around the horizon for the distance field"
    )
    # Weights.
    weight_max_vel_x: float = Field(2.0, ge=0.0, le=1e4, description="velocity limit penalty")
    weight_max_vel_theta: float = Field(1.0, ge=0.0, le=1e4, description="yaw-rate limit penalty")
    weight_acc_lim_x: float = Field(1.0, ge=0.0, le=1e4, description="linear acceleration limit penalty")
    weight_acc_lim_theta: float = Field(1.0, ge=0.0, le=1e4, description="angular acceleration limit penalty")
    weight_kinematics_nh: float = Field(1000.0, ge=0.0, le=1e6, description="non-holonomic (arc) constraint")
    weight_kinematics_forward_drive: float = Field(
        1.0, ge=0.0, le=1e6, description="penalty on driving backwards"
    )
    weight_optimaltime: float = Field(1.0, ge=0.0, le=1e4, description="time optimality (sum of time gaps)")
    weight_shortest_path: float = Field(
        0.0, ge=0.0, le=1e4, description="shortest path (sum of segment lengths)"
    )
    weight_obstacle: float = Field(50.0, ge=0.0, le=1e6, description="min_obstacle_dist penalty")
    obstacle_cost_exponent: float = Field(
        1.0,
        ge=1.0,
        le=8.0,
        description="teb_local_planner's exponent on the min_obstacle_dist violation (error = min_dist * "
        "(e / min_dist) ** exponent): above 1, shallow intrusions are nearly free and deep ones dominate",
    )
    weight_inflation: float = Field(0.1, ge=0.0, le=1e4, description="inflation_dist penalty")
    weight_viapoint: float = Field(1.0, ge=0.0, le=1e4, description="distance to the via-points")
    weight_adapt_factor: float = Field(
        2.0, ge=1.0, le=10.0, description="obstacle weight factor per outer loop"
    )
    penalty_epsilon: float = Field(0.05, ge=0.0, le=1.0, description="safety margin inside the limits")
    # Solver.
    no_outer_iterations: int = Field(4, ge=1, le=20, description="outer loops (resize, reassociate, weights)")
    no_inner_iterations: int = Field(
        5, ge=1, le=50, description="Levenberg-Marquardt iterations per outer loop"
    )
    max_planning_time: float | None = Field(
        0.08,
        gt=0.0,
        le=5.0,
        description="s; the optimisation stops at this wall-clock budget (bounded cycle time); None: only "
        "the iteration counts bound it (the benchmark: its outcomes must not depend on the machine's load)",
    )
    # Homotopy classes.
    enable_homotopy_class_planning: bool = Field(True, description="optimise bands in distinct topologies")
    max_number_classes: int = Field(3, ge=1, le=10, description="candidate bands optimised in parallel")
    selection_cost_hysteresis: float = Field(
        0.85,
        gt=0.0,
        le=1.0,
        description="a new class wins only below this fraction of the current one's cost",
    )
    homotopy_max_obstacles: int = Field(
        6, ge=0, le=20, description="obstacle clusters nearest the start-goal corridor used to make keypoints"
    )
    homotopy_corridor_width: float = Field(
        3.0, ge=0.0, le=20.0, description="m; clusters this close to the start-goal segment make keypoints"
    )
    homotopy_keypoint_clearance: float = Field(
        0.4,
        ge=0.0,
        le=5.0,
        description="m beyond the footprint's side + min_obstacle_dist at which keypoints are placed",
    )
    # Feasibility and failure handling.
    feasibility_check_no_poses: int = Field(5, ge=1, le=50, description="poses checked against the footprint")
    stall_reset_cycles: int | None = Field(
        10,
        ge=1,
        le=1000,
        description="consecutive 'ok' cycles commanding ~zero velocity (|v|, |omega| below the oscillation "
        "eps fractions of the limits) away from the goal after which the warm-start bands are dropped and "
        "re-seeded from the global plan (an optimiser stuck in a local minimum); None: never",
    )
    stall_progress_cycles: int | None = Field(
        24,
        ge=2,
        le=1000,
        description="deviation from the paper: also a stall (same re-seed) when the robot's pose over this "
        "many consecutive 'ok' cycles stayed within stall_progress_dist and stall_progress_yaw of the "
        "first: a band caught in a local minimum that commands forward / back (e.g. its first edge "
        "sideways of the robot) is not caught by the ~zero-command test; None: off",
    )
    stall_progress_dist: float = Field(0.15, ge=0.0, le=5.0, description="m; see stall_progress_cycles")
    stall_progress_yaw: float = Field(0.2, ge=0.0, le=3.2, description="rad; see stall_progress_cycles")
    stall_clearance_factor: float = Field(
        1.0,
        gt=0.0,
        le=1.0,
        description="deviation from the paper (1: off): each stall re-seed or oscillation multiplies the "
        "min_obstacle_dist used by the optimiser by this factor (down to stall_clearance_min), so a passage "
        "narrower than the clearance can still be driven; it returns to min_obstacle_dist after "
        "stall_clearance_restore_cycles moving cycles",
    )
    stall_clearance_min: float = Field(
        0.2, ge=0.0, le=5.0, description="m; lowest min_obstacle_dist the stall handling may use"
    )
    stall_clearance_restore_cycles: int = Field(
        24, ge=1, le=1000, description="consecutive moving cycles before the full min_obstacle_dist returns"
    )
    oscillation_reseed: bool = Field(
        True,
        description="deviation from the paper: an oscillation also drops the warm-start bands, so the next "
        "cycle re-seeds them from the global plan (a band caught in a local minimum, e.g. a first edge "
        "sideways of the robot, commands forward / back without progress and is otherwise kept)",
    )
    oscillation_window: int = Field(12, ge=3, le=100, description="commands in the oscillation detector")
    oscillation_v_eps: float = Field(
        0.1, ge=0.0, le=1.0, description="|mean v| / max_vel_x below which we may oscillate"
    )
    oscillation_omega_eps: float = Field(
        0.1, ge=0.0, le=1.0, description="|mean omega| / max_vel_theta below which we may oscillate"
    )
    oscillation_sign_changes: int = Field(
        3, ge=1, le=50, description="omega sign flips that mean oscillating"
    )
