# One configuration for any terrain, for either sensor (LiDAR or the monocular camera), with no per-world
# values: real-params' cloth, map, A* and TEB, plus the mechanisms that let it adapt to a terrain it was not
# tuned on. The paper's released values, per world where the paper had them, stay the `real-params` and
# `sim-tuned` presets (the benchmark's paper rows).
name: all-terrain
base: real-params
ground:
  csf:
    # The cloth follows the terrain it sees: the configured (real-params) cloth where the cloud is flat, a
    # soft cloth with slope smoothing on slopes and rolling ground, where a stiff cloth hangs under the hills
    # and marks them as obstacles.
    adaptive: true
    # Points at the wheels' level under and around the footprint that stand above the cloth mean the cloth
    # missed the ground the robot stands on: re-segment with a softer cloth and keep the result that passes.
    footprint_check: recover
mapping:
  elevation:
    # LiDAR points more than 0.3 m above the robot's body, in cells where the ground shows beneath them,
    # are crowns and branches the robot drives under; where no ground shows (the top of a wall or a tall
    # rock whose foot a rise hides) they stay obstacles. Camera clouds keep every point.
    overhang_clearance: 0.3
  costmap:
    # Terrain steeper than the robot's max_slope_deg is lethal; gentler slopes cost in proportion.
    slope_cost: true
planning:
  local:
    # A skid-steer robot turns in place and backs up where its footprint cannot turn forward (each
    # manoeuvre checked against the costmap before it starts); the paper's runs were forward only.
    manoeuvre:
      enabled: true
