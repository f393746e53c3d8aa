# The EKF in the loop, simulator: the continuous odom-frame filter. Wheel odometry body velocities (vz = 0
# on a slope holds the robot on its pitched x axis) + IMU roll, pitch, yaw and yaw rate. 3D, so the LiDAR
# points are placed with the estimated tilt and height on sloped terrain. Starts at the known start pose.
frequency: 50.0
two_d_mode: false
world_frame: odom
initial_covariance: [1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6]
sensors:
  odom:
    kind: odometry
    config: [false, false, false,  false, false, false,  true, true, true,  false, false, false,  false, false, false]
    timeout: 0.5
    twist_rejection_threshold: 10.0
  imu:
    kind: imu
    config: [false, false, false,  true, true, true,  false, false, false,  false, false, true,  false, false, false]
    timeout: 0.5
    pose_rejection_threshold: 10.0
