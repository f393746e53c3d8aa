"""The built-in simulator: ray-cast scene of a world, skid-steer robot on its terrain, LiDAR and camera.

Frames: ``odom`` = the world file's frame; ``base_link`` 0.46 m above the ground at the footprint centre.
Default mounts (see ``stack.sim.config``): LiDAR at (0, 0, 0.55) in base_link (1.01 m above ground), dome
from -60 to +30 deg elevation; camera at (0.85, 0, 0.30) (0.76 m above ground), level, looking forward,
``sensor_pose`` / ``T_base_camera`` in the optical frame (z forward, x right, y down).
"""

from stack.sim.camera import CameraModel, pixel_directions
from stack.sim.collision import ColliderSet, Collision
from stack.sim.config import CameraConfig, GrassConfig, LidarConfig, MountConfig, RobotConfig, SimConfig
from stack.sim.lidar import LidarModel, lidar_directions
from stack.sim.robot import terrain_pose, wheel_offsets
from stack.sim.scene import RayHits, Scene
from stack.sim.simulator import ImuTruth, Simulator

__all__ = [
    "CameraConfig",
    "CameraModel",
    "ColliderSet",
    "Collision",
    "GrassConfig",
    "ImuTruth",
    "LidarConfig",
    "LidarModel",
    "MountConfig",
    "RayHits",
    "RobotConfig",
    "Scene",
    "SimConfig",
    "Simulator",
    "lidar_directions",
    "pixel_directions",
    "terrain_pose",
    "wheel_offsets",
]
