# Clearpath Warthog as driven for RELLIS-3D: Ouster OS1-64 on the sensor mast, Basler (pylon) camera below it.
# Body: Clearpath's published 1.52 x 1.38 m footprint, 0.83 m tall, 18 km/h top speed.
# RELLIS-3D gives the os1 -> camera transform (its transforms.yaml, used below) but no base_link -> os1
# mount. ASSUMED mount: the OS1 0.70 m above base_link on the centre line, 0.15 m behind the axle centre,
# yawed by pi (the OS1 sensor frame's x axis points to its connector, to the rear). Replace it with the
# measured mount of your own robot; a recording's tf_static overrides it.
name: warthog-rellis3d
robot:
  footprint: [[0.76, 0.69], [-0.76, 0.69], [-0.76, -0.69], [0.76, -0.69]]
  base_height: 0.30
  body_height: 1.40
  wheel_base: 1.10
  track_width: 1.05
  max_vel_forward: 5.0
  max_vel_backward: 1.0
  max_yaw_rate: 2.0
  max_acc_linear: 2.0
  max_acc_angular: 2.0
  max_slope_deg: 30.0
state_topic: /odometry/filtered
lidar:
  topic: /os1_cloud_node/points
  frame: os1_lidar
  extrinsic: {xyz: [-0.15, 0.0, 0.70], rpy: [0.0, 0.0, 3.14159265]}
camera:
  topic: /pylon_camera_node/image_raw
  info_topic: /pylon_camera_node/camera_info
  frame: pylon_camera
  # base_link -> os1 (assumed, above) composed with RELLIS-3D's os1 -> pylon_camera transform
  # (t = -0.1317 0.0387 -0.1725 m, q = x 0.5121 y 0.4902 z -0.4923 w -0.5051)
  extrinsic: {xyz: [-0.018345, -0.038704, 0.527462], rpy: [-1.575900, 0.008932, -1.605427]}
  # RELLIS-3D's camera_info.txt (fx fy cx cy) at the 1920 x 1200 Basler resolution
  intrinsics: {width: 1920, height: 1200, fx: 2813.643275, fy: 2808.326079, cx: 969.285772, cy: 624.049972}
imu:
  topic: /vectornav/IMU
  frame: vectornav
  extrinsic: {xyz: [0.0, 0.0, 0.40]}
odometry:
  topic: /warthog_velocity_controller/odom
  frame: odom
gnss:
  topic: /vectornav/GPS
  frame: vectornav
  extrinsic: {xyz: [0.0, 0.0, 0.40]}
