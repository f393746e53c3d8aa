# robot_localization's test_ekf_localization_node_bag1 setup for its test1.bag (Clearpath Husky, parking lot):
# + GPS fixes (x, y) through the navsat transform (datum = first fix, heading from the IMU + yaw_offset): the
# map-frame instance. This IMU's absolute yaw wanders by tens of degrees over the drive (a magnetometer near
# cars), so here the IMU gives roll, pitch, rates and acceleration and GPS corrects the gyro-integrated yaw.
# The IMU is mounted rotated: base_link -> imu_link = (0, -0.3, 0.52), roll +pi/2, yaw -pi/2.
frequency: 30.0
two_d_mode: false
world_frame: map
process_noise: [0.05, 0.05, 0.06, 0.03, 0.03, 0.06, 0.025, 0.025, 0.04, 0.01, 0.01, 0.02, 0.01, 0.01, 0.015]
initial_covariance: [1.0e-9, 1.0e-9, 1.0e-9, 1.0e-9, 1.0e-9, 1.0e-9, 1.0e-9, 1.0e-9, 1.0e-9, 1.0e-9, 1.0e-9, 1.0e-9, 1.0e-9, 1.0e-9, 1.0e-9]
sensors:
  odom0:
    kind: odometry
    topic: /husky_velocity_controller/odom
    config: [false, false, false,  false, false, false,  true, true, true,  false, false, false,  false, false, false]
    timeout: 0.5
  imu0:
    kind: imu
    topic: /imu/data
    config: [false, false, false,  true, true, false,  false, false, false,  true, true, true,  true, true, true]
    remove_gravitational_acceleration: true
    timeout: 0.5
    mount: {xyz: [0.0, -0.3, 0.52], rpy: [1.5707963, 0.0, -1.5707963]}
  gps0:
    kind: gnss
    topic: /fix
    config: [true, true, false,  false, false, false,  false, false, false,  false, false, false,  false, false, false]
    pose_rejection_threshold: 10.0
    timeout: 2.0
navsat:
  yaw_source: imu
  magnetic_declination: 0.0
