# A small hand-written world: one of every obstacle kind on flat ground (see ../README.md).
# Load it with `offroad-nav world show settings/worlds/examples/clearing.yaml --out clearing.png`.
name: clearing
description: Hand-written example - a 30 x 20 m clearing with one obstacle of each kind.
terrain:
  kind: flat
  extent: [-5.0, 25.0, -10.0, 10.0]   # xmin, xmax, ymin, ymax (m, odom)
  height: 0.0
start: {x: 0.0, y: 0.0, yaw: 0.0}     # yaw 0 = facing +x
goals:
  far: {x: 20.0, y: 0.0}
  left: {x: 12.0, y: 7.0}
reference_paths:
  far:
    points: [[0.0, 0.0], [8.0, -3.0], [14.0, -3.0], [20.0, 0.0]]
    reliable: true
    note: drawn by hand around the box and the rock
obstacles:
  - {kind: cube, id: cube_1, x: 5.0, y: 2.0, z: 0.5, yaw: 0.3, size: [1.0, 1.0, 1.0]}
  - {kind: box, id: crate, x: 10.0, y: 0.0, z: 0.75, yaw: 0.0, size: [2.0, 4.0, 1.5]}
  - kind: tree
    id: fir_1
    x: 15.0
    y: 4.0
    ground_z: 0.0
    trunk_radius: 0.08          # collider
    trunk_collider: true
    crown_radius: 1.6           # seen by the sensors, not a collider
    lowest_branch_z: 0.4
    top_z: 8.0
  - kind: rock
    id: boulder
    footprint: [[15.0, -1.0], [17.0, -1.5], [17.5, 0.5], [16.0, 1.2]]   # convex, counter-clockwise
    ground_z: 0.0
    height_above_ground: 1.2
  - {kind: wall, id: wall_south, x: 10.0, y: -9.5, z: 2.5, yaw: 0.0, size: [30.0, 1.0, 5.0]}
grass:
  - {id: grass_1, x: 6.0, y: -5.0, yaw: 0.5, size: [3.2, 1.35], ground_z: 0.0, height: 1.9}
