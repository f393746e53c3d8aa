# Simulator (stack/sim/sensors.py): map-frame instance, wheel odometry + IMU + GNSS (5 Hz). 2D.
frequency: 30.0
two_d_mode: true
world_frame: map
initial_covariance: [1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6]
sensors:
  odom:
    kind: odometry
    config: [false, false, false,  false, false, false,  true, true, false,  false, false, false,  false, false, false]
    timeout: 0.5
    twist_rejection_threshold: 10.0
  imu:
    kind: imu
    config: [false, false, false,  false, false, true,  false, false, false,  false, false, true,  true, false, false]
    timeout: 0.5
  gnss:
    kind: gnss
    config: [true, true, false,  false, false, false,  false, false, false,  false, false, false,  false, false, false]
    pose_rejection_threshold: 5.0
    timeout: 1.0
navsat:
  datum: [48.7133, 2.2089, 160.0]   # = SimSensorsConfig.datum: the map frame is ENU at the sim's odom origin
