# The paper's "real-params" configuration (LARIAD/Offroad-Nav released values), for the default robot.
# Used for LiDAR real-params and for the monocular runs, in every world.
name: real-params
ground:
  csf:
    cloth_resolution: 0.5
    rigidness: 3
    time_step: 0.65
    iterations: 100
    class_threshold: 0.05
    slope_smooth: false
mapping:
  elevation:
    length: 30.0
    resolution: 0.5
    # Clearing hysteresis for LiDAR clouds (not in the paper; 1 = the paper): a stored obstacle cell is lowered
    # only after 3 consecutive scans saw it lower. Sparse returns from a thin obstacle edge several metres away
    # (a fir's lowest branches) hit a 0.5 m cell in one scan and miss it in the next; lowering at once would
    # open and close such a passage every few scans and make the global route flip with it.
    lidar_clear_updates: 3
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
    path_resolution: 0.5
    replan_rate_hz: 2.0
    # Planning safety margin (not in the paper; 0 = the paper): prefer paths whose centre line keeps 1.1 m
    # from lethal cells, i.e. 0.5 m of clearance beyond the footprint's sides, so A* avoids passages TEB's
    # clearance cannot pass; falls back to the plain costmap when none exists.
    min_clearance: 1.1
    # Route hysteresis (not in the paper; 0 = the paper; Nav2 / move_base practice): a periodic replan keeps the
    # current path while it stays collision-free (and keeps min_clearance, when the fresh plan has it) and the
    # robot near it unless the fresh plan is 15 % cheaper, so
    # A* does not alternate between two near-equal routes around an obstacle group (a new goal, a blocked path
    # or a recovery always replan from scratch).
    switch_margin: 0.15
    # Optimistic fallback for camera maps (not in the paper; 0 = the paper: no path is a recovery, six abort the
    # goal): when A* finds no path, plan again with lethal cells last seen by the camera from farther than 6 m
    # passable at a high cost. Monocular depth error grows with range (about 8 %, so one 0.5 m cell at 6 m) and
    # can wall off the far edge of the mapped region; driving on re-observes those cells from closer, where
    # they are either confirmed or cleared. No effect on LiDAR maps.
    camera_trust_range: 6.0
  # The local planner stage: the planner and the goal check it shares with the mission manager.
  local:
    kind: teb
    xy_goal_tolerance: 1.0
    yaw_goal_tolerance: 1.0
  teb:
    max_vel_x: 1.5
    max_vel_x_backwards: 0.0
    max_vel_theta: 2.0
    acc_lim_x: 4.0
    acc_lim_theta: 1.5
    max_global_plan_lookahead_dist: 5.0
    global_plan_viapoint_sep: 5.0
    min_obstacle_dist: 1.0
    inflation_dist: 2.5
    weight_obstacle: 100.0
    weight_inflation: 0.2
    weight_kinematics_nh: 1000.0
    weight_kinematics_forward_drive: 1000.0
    weight_optimaltime: 5.0
    weight_shortest_path: 5.0
    weight_max_vel_x: 4.0
    weight_max_vel_theta: 20.0
    max_number_classes: 2
    dt_ref: 0.3
    dt_hysteresis: 0.1
    max_samples: 20
    penalty_epsilon: 0.1
    obstacle_cost_exponent: 4.0
    # Not in the paper (1.0 = off): each stall / oscillation halves the clearance the optimiser asks for (down
    # to 0.2 m) until the robot moves again, so gaps that leave less than 1.0 m of clearance on each side of
    # the footprint stay drivable. A
    # stall (TEBConfig defaults): 10 ok cycles of ~zero command, or 24 ok cycles in which the robot moved
    # < 0.15 m and turned < 0.2 rad; stalls and oscillations also re-seed the bands from the global plan.
    stall_clearance_factor: 0.5
    selection_cost_hysteresis: 0.8
    costmap_obstacles_behind_robot_dist: 1.5
