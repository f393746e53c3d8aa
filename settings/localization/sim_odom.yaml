# Simulator (stack/sim/sensors.py): odom-frame instance, wheel odometry + IMU, no GNSS. 2D (flat worlds).
frequency: 30.0
two_d_mode: true
world_frame: odom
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
