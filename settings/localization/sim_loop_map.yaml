# The EKF in the loop, simulator: the map-frame filter: the odom filter's inputs + GNSS x, y. Wheel odometry body velocities (vz = 0
# on a slope holds the robot on its pitched x axis) + IMU roll, pitch, yaw and yaw rate. 3D, so the LiDAR
# points are placed with the estimated tilt and height on sloped terrain. Starts at the known start pose.
frequency: 50.0
two_d_mode: false
world_frame: map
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
  gnss:
    kind: gnss
    config: [true, true, false,  false, false, false,  false, false, false,  false, false, false,  false, false, false]
    pose_rejection_threshold: 5.0
    timeout: 2.0
navsat:
  datum: [48.7133, 2.2089, 160.0]   # = the simulated GNSS datum: the map frame is the world file's frame
