# The simulator's own robot (stack/sim): the default 1.9 x 1.2 m skid-steer body, the LiDAR 0.55 m above
# base_link and the camera 0.85 m forward, 0.30 m up (SimConfig's default mounts). The topics are those
# `serve --record` / `bench --record` write, so a simulator recording replays with this file.
name: sim-ugv
robot: {}
state_topic: /ground_truth/odom
lidar:
  topic: /lidar/points
  frame: lidar
  extrinsic: {xyz: [0.0, 0.0, 0.55]}
camera:
  topic: /camera/image
  info_topic: /camera/image/camera_info
  depth_topic: /camera/image/depth     # the simulator's true depth (what the mono stand-in reads)
  labels_topic: /camera/image/labels
  frame: camera_optical
  # body mount (0.85, 0, 0.30) times the optical rotation (z forward, x right, y down)
  extrinsic:
    matrix:
      - [0.0, 0.0, 1.0, 0.85]
      - [-1.0, 0.0, 0.0, 0.0]
      - [0.0, -1.0, 0.0, 0.30]
      - [0.0, 0.0, 0.0, 1.0]
  intrinsics: {width: 640, height: 360, fx: 266.16, fy: 266.16, cx: 320.17, cy: 168.50}
