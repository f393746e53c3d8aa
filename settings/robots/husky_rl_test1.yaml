# Clearpath Husky of robot_localization's test1.bag (parking lot): rotated UM6 IMU, wheel odometry, GPS.
# No LiDAR, no camera: replayed it feeds the localization stage only. The IMU mount is the bag's
# base_link -> imu_link: (0, -0.3, 0.52) m, roll +pi/2, yaw -pi/2 (as settings/localization/husky_test1_*).
name: husky-rl-test1
robot:
  footprint: [[0.495, 0.34], [-0.495, 0.34], [-0.495, -0.34], [0.495, -0.34]]
  base_height: 0.13
  body_height: 0.39
  wheel_base: 0.512
  track_width: 0.555
  max_vel_forward: 1.0
  max_vel_backward: 1.0
  max_yaw_rate: 2.0
  max_acc_linear: 3.0
  max_acc_angular: 6.0
  max_slope_deg: 25.0
state_topic: /husky_velocity_controller/odom
imu:
  topic: /imu/data
  frame: imu_link
  extrinsic: {xyz: [0.0, -0.3, 0.52], rpy: [1.5707963, 0.0, -1.5707963]}
odometry:
  topic: /husky_velocity_controller/odom
  frame: odom
gnss:
  topic: /fix
  frame: gps
timeouts: {gnss_s: 2.0}
