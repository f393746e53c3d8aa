"""The vegetation classifier on the real RELLIS-3D scan and image: per labelled class, where its points go.

The scan (an Ouster OS1 on a Warthog, sensor frame) is mapped once at the real-params settings with
vegetation on, as a LiDAR cloud from the sensor's origin; the same points projected into the camera image
(``transforms.yaml``: the camera in the LiDAR frame) make a camera cloud with the image's colours (the
geometry is the LiDAR's, so this times nothing of a depth network: it tests colour and scatter). For each
class (RELLIS-3D ontology: 3 grass, 19 bush, 4 tree) the fraction of its points in lethal, vegetation and
other cells is reported. RELLIS grass is low, drivable grass; bushes and trees must stay lethal.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from stack.core.messages import LETHAL, CameraIntrinsics, DepthView, PointCloud
from stack.core.transforms import Pose3D
from stack.mapping import CostmapConfig, ElevationMapConfig, MappingPipeline

CLASSES = {"grass": 3, "bush": 19, "tree": 4}
SCAN = "000104"
IMAGE = "frame000104-1581624663_149.jpg"
#: the Ouster's height above the ground on the Warthog (m); only places the robot's pose under the sensor
SENSOR_HEIGHT = 1.1


def _camera(root: Path) -> tuple[np.ndarray, CameraIntrinsics, np.ndarray]:
    """(T_lidar_cam 4x4 optical frame -> LiDAR frame, intrinsics, rgb image)."""
    import cv2
    from scipy.spatial.transform import Rotation

    tf = yaml.safe_load((root / "transforms.yaml").read_text())["os1_cloud_node-pylon_camera_node"]
    q = np.array([tf["q"][k] for k in "xyzw"], dtype=float)
    T_lidar_cam = np.eye(4)  # the camera's pose in the LiDAR frame (the file's parent -> child transform)
    T_lidar_cam[:3, :3] = Rotation.from_quat(q / np.linalg.norm(q)).as_matrix()
    T_lidar_cam[:3, 3] = [tf["t"][k] for k in "xyz"]
    fx, fy, cx, cy = (float(v) for v in (root / "camera_info.txt").read_text().split())
    rgb = cv2.cvtColor(cv2.imread(str(root / IMAGE)), cv2.COLOR_BGR2RGB)
    K = CameraIntrinsics(width=rgb.shape[1], height=rgb.shape[0], fx=fx, fy=fy, cx=cx, cy=cy)
    return T_lidar_cam, K, rgb


def _in_image(points: np.ndarray, T_lidar_cam: np.ndarray, K: CameraIntrinsics) -> np.ndarray:
    p = (points - T_lidar_cam[:3, 3]) @ T_lidar_cam[:3, :3]
    z = p[:, 2]
    front = z > 0.5
    zs = np.where(front, z, 1.0)
    u, v = K.fx * p[:, 0] / zs + K.cx, K.fy * p[:, 1] / zs + K.cy
    return front & (u >= 0) & (u < K.width) & (v >= 0) & (v < K.height)


def _fractions(out, points: np.ndarray, labels: np.ndarray) -> dict[str, dict[str, float]]:
    local = out.local
    ij = local.world_to_cell(points[:, :2])
    ok = local.in_bounds(ij)
    cost = np.full(len(points), 255, dtype=np.uint8)
    cost[ok] = local.data[ij[ok, 0], ij[ok, 1]]
    veg = np.zeros(len(points), dtype=bool)
    if out.vegetation is not None:
        veg[ok] = out.vegetation[ij[ok, 0], ij[ok, 1]]
    res = {}
    for name, cls in CLASSES.items():
        m = ok & (labels == cls)
        n = int(np.count_nonzero(m))
        res[name] = {
            "points": n,
            "lethal": round(float(np.mean(cost[m] == LETHAL)), 4) if n else float("nan"),
            "vegetation": round(float(np.mean(veg[m])), 4) if n else float("nan"),
        }
    return res


def rellis_vegetation(root: Path, *, vegetation_cost: int = 100) -> dict:
    """Per-class fractions of the RELLIS points in lethal and in vegetation cells: ``lidar`` (the scan as
    a LiDAR cloud), ``camera`` (its points inside the image, coloured by it, as a camera cloud) and
    ``off`` (the LiDAR map with vegetation off, today's behaviour)."""
    raw = np.fromfile(root / f"{SCAN}.bin", dtype=np.float32).reshape(-1, 4)
    labels = np.fromfile(root / f"{SCAN}.label", dtype=np.uint32) & 0xFFFF
    keep = np.any(raw[:, :3] != 0, axis=1)
    pts, labels = raw[keep, :3].astype(np.float32), labels[keep]
    pose = Pose3D(0.0, 0.0, -SENSOR_HEIGHT + 0.46, 0.0, 0.0, 0.0)
    elevation = ElevationMapConfig(
        resolution=0.5, camera_confirm_updates=1, camera_drop_blind_points=False, clear_seen_through=False
    )
    result: dict = {}
    for case, cost in (("off", None), ("lidar", vegetation_cost)):
        pipe = MappingPipeline(elevation, CostmapConfig(thresholds=[0.3], vegetation_cost=cost))
        cloud = PointCloud(t=0.0, frame="odom", points=pts, source="lidar", sensor_origin=np.zeros(3))
        result[case] = _fractions(pipe.update(cloud, pose), pts, labels)
    T_lidar_cam, K, rgb = _camera(root)
    seen = _in_image(pts.astype(np.float64), T_lidar_cam, K)
    view = DepthView(np.full((K.height, K.width), np.inf, np.float32), K, T_lidar_cam, rgb)
    pipe = MappingPipeline(elevation, CostmapConfig(thresholds=[0.3], vegetation_cost=vegetation_cost))
    cloud = PointCloud(t=0.0, frame="odom", points=pts[seen], source="mono", depth_view=view)
    result["camera"] = _fractions(pipe.update(cloud, pose), pts[seen], labels[seen])
    return result


def format_rellis(result: dict) -> list[str]:
    """Text lines of :func:`rellis_vegetation`'s result."""
    lines = ["RELLIS-3D 000104 (0.5 m cells): fraction of each class's points in lethal / vegetation cells"]
    for case in ("off", "lidar", "camera"):
        parts = [
            f"{name} {v['points']} pts lethal {v['lethal']:.2f} veg {v['vegetation']:.2f}"
            for name, v in result[case].items()
        ]
        lines.append(f"  {case:>6}: " + "; ".join(parts))
    return lines
