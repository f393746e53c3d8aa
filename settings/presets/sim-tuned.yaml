# The paper's "sim-tuned" configuration (LARIAD/Offroad-Nav released values), for the default robot.
# `world_overrides` apply on top for a given world name (the hard world used a softer cloth with slope smoothing).
name: sim-tuned
ground:
  csf:
    cloth_resolution: 0.15
    rigidness: 6
    time_step: 0.3
    iterations: 100
    class_threshold: 0.05
    slope_smooth: false
mapping:
  elevation:
    length: 30.0
    resolution: 0.15
  costmap:
    thresholds: [0.30]
    # The released global costmap's inflation_radius (1.5 m): A* pays for cells near obstacles, so it prefers
    # passages TEB's clearance can pass. The decay rate is cost_scaling_factor's default 3.0 /m (ROS's
    # default 10 leaves almost no cost beyond the robot's inscribed radius).
    inflation_radius: 1.5
planning:
  # Grid A* on the inflated global costmap (unknown cells allowed, periodic replanning).
  astar:
    neutral_cost: 50.0
    cost_factor: 0.8
    allow_unknown: true
    unknown_cost: 50.0
    goal_snap_radius: 1.0
    path_resolution: 0.15
    replan_rate_hz: 2.0
    # Planning safety margin (not in the paper; 0 = the paper): prefer paths whose centre line keeps 0.8 m
    # from lethal cells, i.e. 0.2 m of clearance beyond the footprint's sides (TEB's min_obstacle_dist), so A*
    # avoids passages TEB's clearance cannot pass; falls back to the plain costmap when none exists.
    min_clearance: 0.8
    # Route hysteresis (not in the paper; 0 = the paper; Nav2 / move_base practice): a periodic replan keeps the
    # current path while it stays collision-free and the robot near it unless the fresh plan is 15 % cheaper, so
    # A* does not alternate between two near-equal routes around an obstacle group (a new goal, a blocked path
    # or a recovery always replan from scratch).
    switch_margin: 0.15
  # The local planner stage: the planner and the goal check it shares with the mission manager.
  local:
    kind: teb
    xy_goal_tolerance: 1.0
    yaw_goal_tolerance: 1.0
  teb:
    max_vel_x: 5.0
    max_vel_x_backwards: 0.5
    max_vel_theta: 1.0
    acc_lim_x: 2.0
    acc_lim_theta: 1.0
    max_global_plan_lookahead_dist: 2.0
    global_plan_viapoint_sep: 0.1
    min_obstacle_dist: 0.2
    inflation_dist: 0.1
    weight_obstacle: 100.0
    weight_inflation: 0.2
    weight_kinematics_nh: 1000.0
    weight_kinematics_forward_drive: 1.0
    weight_optimaltime: 1.0
    weight_shortest_path: 0.1
    weight_max_vel_x: 2.0
    weight_max_vel_theta: 2.0
    max_number_classes: 3
    dt_ref: 0.3
    dt_hysteresis: 0.1
    max_samples: 500
    penalty_epsilon: 0.1
    # obstacle_cost_exponent: the released 4 would make intrusions into this preset's 0.2 m clearance nearly
    # free (about 0.1 m would be left); the plain hinge (default 1.0) keeps it, real-params uses 4.
    # selection_cost_hysteresis: the released 1.0 means no hysteresis; the default 0.85 keeps the chosen
    # homotopy class from flipping between cycles.
    costmap_obstacles_behind_robot_dist: 1.5
world_overrides:
  hard:
    ground:
      csf:
        rigidness: 1
        time_step: 0.5
        slope_smooth: true
