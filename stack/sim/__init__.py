"""The built-in simulator: ray-cast scene of a world, skid-steer robot on its terrain, LiDAR and camera."""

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
