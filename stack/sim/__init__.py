"""The built-in simulator: ray-cast scene of a world, skid-steer robot on its terrain, LiDAR and camera.

Frames: ``odom`` = the world file's frame; ``base_link`` at the footprint centre, the robot's
``base_height`` above the ground (``stack.core.RobotModel``). Default mounts (see ``stack.sim.config``):
LiDAR at (0, 0, 0.55) in base_link, dome from -60 to +30 deg elevation; camera at (0.85, 0, 0.30), level,
looking forward, ``sensor_pose`` / ``T_base_camera`` in the optical frame (z forward, x right, y down).
"""

from stack.sim.camera import CameraModel, pixel_directions
from stack.sim.collision import ColliderSet, Collision
from stack.sim.config import CameraConfig, DriveConfig, GrassConfig, LidarConfig, MountConfig, SimConfig
from stack.sim.lidar import LidarModel, lidar_directions
from stack.sim.robot import terrain_pose
from stack.sim.scene import RayHits, Scene
from stack.sim.simulator import ImuTruth, Simulator

__all__ = [
    "CameraConfig",
    "CameraModel",
    "ColliderSet",
    "Collision",
    "DriveConfig",
    "GrassConfig",
    "ImuTruth",
    "LidarConfig",
    "LidarModel",
    "MountConfig",
    "RayHits",
    "Scene",
    "SimConfig",
    "Simulator",
    "lidar_directions",
    "pixel_directions",
    "terrain_pose",
]
