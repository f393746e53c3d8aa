"""The mapping stage: CSF ground segmentation -> elevation map -> local and global costmaps."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from stack.core.messages import LETHAL, Costmap, PointCloud
from stack.core.robot import RobotModel
from stack.core.transforms import Pose3D
from stack.mapping.cell_stats import crop_to_window
from stack.mapping.config import CostmapConfig, ElevationMapConfig
from stack.mapping.costmap import finalize_unknown, inflate, obstacle_costs
from stack.mapping.elevation import ElevationMap
from stack.mapping.fusion import confident_heights
from stack.mapping.global_map import GlobalHeightMap
from stack.mapping.noise import PointNoise, lidar_range_sigma, mono_range_sigma, optical_depth, point_noise
from stack.mapping.slope import slope_costs, slope_deg, with_slope_costs, with_steep_as_obstacles
from stack.mapping.vegetation import VegetationMap, observe, with_vegetation_costs
from stack.mapping.vegetation_evidence import WindowGeometry
from stack.mapping.visibility import clear_seen_through, free_space_evidence, ground_hidden

if TYPE_CHECKING:
    from stack.ground import CSFConfig

log = logging.getLogger(__name__)

#: ``f(points (N, 3), config, *, warm_start) -> result`` with ``height_above_cloth (N,)``,
#: ``ground_mask (N,)`` and ``cloth``: the contract of ``stack.ground.cloth_simulation_filter``.
GroundFilter = Callable[..., Any]


@dataclass(frozen=True)
class MappingOutput:
    """One mapping update. ``local``: raw (uninflated) robot-centric costmap; ``local_inflated``: the same
    inflated; ``global_``: the inflated global costmap (odom, fixed); ``obstacle_height`` / ``ground_height``:
    unrolled (ny, nx) layers aligned with ``local``; ``points`` / ``ground_mask``: the cropped cloud that was
    segmented; ``ground_check``: the adaptive filter's choice and the footprint check
    (``stack.ground.adaptive.GroundCheck``; None when both are off or the config is not a CSF config);
    ``timings``: milliseconds of ``csf``, ``map``, ``costmap`` and ``total``;
    ``global_view_range``: aligned with ``global_``, the camera-to-cell distance of each cell's latest camera
    observation, 0 where a LiDAR scan set it, NaN where unknown (the global planner's
    ``camera_trust_range``); ``vegetation``: aligned with ``local``, the cells classified as traversable
    vegetation (None when ``vegetation_cost`` is off)."""

    t: float
    local: Costmap
    local_inflated: Costmap
    global_: Costmap
    obstacle_height: np.ndarray
    ground_height: np.ndarray
    points: np.ndarray
    ground_mask: np.ndarray
    cloth: Any = None
    ground_check: Any = None
    timings: dict[str, float] = field(default_factory=dict)
    global_view_range: np.ndarray | None = None
    vegetation: np.ndarray | None = None

    @property
    def elevation(self) -> dict[str, np.ndarray]:
        """The elevation layers by name."""
        return {"obstacle_height": self.obstacle_height, "ground_height": self.ground_height}


def _sensor_xy(view: Any, robot_pose: Pose3D) -> tuple[float, float]:
    """The camera's (x, y) in odom from the cloud's depth view, else the robot's."""
    if view is not None:
        T = np.asarray(view.T_odom_cam)
        return float(T[0, 3]), float(T[1, 3])
    return float(robot_pose.x), float(robot_pose.y)


def _default_filter() -> tuple[GroundFilter, type]:
    from stack.ground import CSFConfig, cloth_simulation_filter

    return cloth_simulation_filter, CSFConfig


class MappingPipeline:
    """Runs CSF (warm-started from the previous cloth) on the cloud cropped to the map window, fuses the
    per-point heights into the elevation map and derives the costmaps.

    ``ground_filter`` replaces ``stack.ground.cloth_simulation_filter`` (tests, other segmenters); with it,
    ``csf_cfg`` is passed through untouched. ``robot`` gives the footprint (footprint clearing) and the
    inscribed radius (inflation). Configs change between updates with :meth:`set_config`.
    """

    def __init__(
        self,
        elevation_cfg: ElevationMapConfig | None = None,
        costmap_cfg: CostmapConfig | None = None,
        csf_cfg: CSFConfig | None = None,
        *,
        ground_filter: GroundFilter | None = None,
        robot: RobotModel | None = None,
    ):
        if ground_filter is None:
            ground_filter, csf_type = _default_filter()
            csf_cfg = csf_cfg if csf_cfg is not None else csf_type()
        self._filter = ground_filter
        self.robot = robot if robot is not None else RobotModel()
        self._inscribed = self.robot.inscribed_radius
        self.elevation_cfg = elevation_cfg if elevation_cfg is not None else ElevationMapConfig()
        self.costmap_cfg = costmap_cfg if costmap_cfg is not None else CostmapConfig()
        self.csf_cfg = csf_cfg
        self.map: ElevationMap | None = None
        self.global_map: GlobalHeightMap | None = None
        #: accumulated vegetation evidence (with ``costmap.vegetation_cost`` set), on the global map's square
        self.vegetation: VegetationMap | None = None
        self._cloth = None
        self._check_state: str | None = None

    def set_config(
        self,
        *,
        elevation: ElevationMapConfig | None = None,
        costmap: CostmapConfig | None = None,
        csf: CSFConfig | None = None,
    ) -> None:
        """Apply new configs before the next update. A new map length or resolution rebuilds the local map
        (memory lost); a new resolution or ``global_length`` rebuilds the global map around the robot; a new
        CSF config drops the warm start. Thresholds and inflation apply to the stored heights directly."""
        if elevation is not None:
            if (elevation.length, elevation.resolution) != (
                self.elevation_cfg.length,
                self.elevation_cfg.resolution,
            ):
                self.map = None
                if elevation.resolution != self.elevation_cfg.resolution:
                    self.global_map, self.vegetation = None, None
                    self._cloth = None
            elif self.map is not None:
                self.map.config = elevation
            self.elevation_cfg = elevation
        if costmap is not None:
            if costmap.global_length != self.costmap_cfg.global_length:
                self.global_map, self.vegetation = None, None
            self.costmap_cfg = costmap
        if csf is not None:
            self.csf_cfg = csf
            self._cloth = None

    def reset(self) -> None:
        """Forget the maps and the cloth (next update starts fresh around the robot)."""
        self.map, self.global_map, self.vegetation, self._cloth = None, None, None, None

    def _crop(self, points: np.ndarray) -> np.ndarray:
        """Points inside the map window with finite coordinates (NaN/inf x, y fail the bounds test)."""
        assert self.map is not None
        return crop_to_window(points, self.map.origin, self.map.n * self.map.resolution)

    def _costmap(self, t: float, frame: str, data: np.ndarray, origin: tuple[float, float]) -> Costmap:
        return Costmap(t=t, frame=frame, data=data, resolution=self.elevation_cfg.resolution, origin=origin)

    def _follow(self, cloud: PointCloud, robot_pose: Pose3D) -> None:
        """Create the maps at the first cloud, move the local map with the robot and clear its footprint
        (``footprint_clearing``)."""
        if self.map is None:
            self.map = ElevationMap(self.elevation_cfg, center=(robot_pose.x, robot_pose.y))
        if self.global_map is None:
            self.global_map = GlobalHeightMap(
                self.elevation_cfg.resolution, self.costmap_cfg.global_length, (robot_pose.x, robot_pose.y)
            )
        emap, ecfg = self.map, self.elevation_cfg
        emap.move_to(robot_pose.x, robot_pose.y)
        camera = cloud.source == "mono"
        if ecfg.footprint_clearing == "all" or (ecfg.footprint_clearing == "camera" and camera):
            r = self.robot  # its footprint's centred bounding rectangle
            held = emap.clear_footprint(
                robot_pose.x, robot_pose.y, robot_pose.yaw, 2 * r.half_length, 2 * r.half_width
            )
            if held:
                log.debug("footprint clearing: %d cells under the robot held an obstacle", held)

    def _segment(self, pts: np.ndarray, robot_pose: Pose3D) -> tuple[np.ndarray, np.ndarray, Any]:
        """(height above the cloth (N,) float32, ground mask (N,) bool, ground check or None) of the cropped
        points; the cloth warm-starts the next cloud's."""
        if len(pts) < 3:
            return np.zeros(len(pts), dtype=np.float32), np.ones(len(pts), dtype=bool), None
        check = None
        if self._adaptive:
            result, check = self._segment_adaptive(pts, robot_pose)
        else:
            result = self._filter(pts, self.csf_cfg, warm_start=self._cloth)
        self._cloth = result.cloth
        return (
            np.asarray(result.height_above_cloth, dtype=np.float32),
            np.asarray(result.ground_mask, dtype=bool),
            check,
        )

    def _segment_adaptive(self, pts: np.ndarray, robot_pose: Pose3D) -> tuple[Any, Any]:
        """The CSF chosen for the terrain, and the footprint check (logged when its verdict changes)."""
        from stack.ground import FootprintArea, segment_ground

        cfg, r = self.csf_cfg, self.robot
        m = cfg.footprint_margin
        lethal = max(self.costmap_cfg.thresholds)
        area = FootprintArea(
            robot_pose.matrix(), r.half_length + m, r.half_width + m, r.base_height, tolerance=lethal
        )
        result, check = segment_ground(
            pts, cfg, self._filter, area=area, lethal_height=lethal, warm_start=self._cloth
        )
        if check.state != self._check_state:
            if check.state in ("flagged", "recovered"):
                log.warning("ground filter check %s: %s", check.state, check.reason)
            elif self._check_state in ("flagged", "recovered"):
                log.info("ground filter check %s again (regime %s)", check.state, check.regime)
            self._check_state = check.state
        return result, check

    @property
    def _adaptive(self) -> bool:
        """Whether the segmentation runs through ``stack.ground.adaptive``: a CSF config (with any filter)
        whose adaptation or footprint check is on."""
        from stack.ground import CSFConfig

        cfg = self.csf_cfg
        return isinstance(cfg, CSFConfig) and (cfg.adaptive or cfg.footprint_check != "off")

    def _map_points(self, cloud: PointCloud, pts: np.ndarray, above: np.ndarray) -> tuple[np.ndarray, ...]:
        """The points (and their heights above the cloth) that update the map: a camera cloud's blind-zone
        points are left out (``camera_drop_blind_points``), and from a LiDAR cloud the overhangs the robot
        passes under (``overhang_clearance``)."""
        view = cloud.depth_view
        if cloud.source == "mono" and view is not None and self.elevation_cfg.camera_drop_blind_points:
            if len(pts):
                cam_z = float(np.asarray(view.T_odom_cam)[2, 3])
                drop = ground_hidden(view, pts, pts[:, 2] - above) & (pts[:, 2] < cam_z)
                if drop.any():
                    keep = ~drop  # compress: several times faster than a boolean index on (N, 3)
                    pts, above = np.compress(keep, pts, axis=0), above[keep]
        if self.elevation_cfg.overhang_clearance is not None and cloud.source != "mono" and len(pts):
            pts, above = self._without_overhangs(pts, above)
        return pts, above

    def _without_overhangs(self, pts: np.ndarray, above: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``pts`` and ``above`` without the points higher than the robot's body plus
        ``overhang_clearance`` above the cloth in cells where the ground shows (a point of the cloud below the
        lowest costmap threshold): there the sensor sees under them, e.g. a crown the robot drives under. A
        cell where only high points show (a wall or a tall rock whose foot a rise of the terrain hides) keeps
        them."""
        limit = self.robot.body_height + float(self.elevation_cfg.overhang_clearance)
        high = above > limit
        if not high.any():
            return pts, above
        res = self.elevation_cfg.resolution
        ij = np.floor(pts[:, :2] / res).astype(np.int64)
        key = ij[:, 0] * (1 << 32) + ij[:, 1]
        ground = np.unique(key[above < min(self.costmap_cfg.thresholds)])
        candidates = np.flatnonzero(high)
        drop = candidates[np.isin(key[candidates], ground)]
        if len(drop) == 0:
            return pts, above
        keep = np.ones(len(pts), dtype=bool)
        keep[drop] = False
        return np.compress(keep, pts, axis=0), above[keep]

    def _fuse_gaussian(
        self, cloud: PointCloud, pts: np.ndarray, above: np.ndarray, robot_pose: Pose3D
    ) -> tuple[np.ndarray, np.ndarray]:
        """``fusion: gaussian``: fuse the points with their noise model, then the depth image's graded
        free-space evidence; returns (confident heights, uncertain) of :func:`confident_heights`. A camera
        cloud's inverse-depth sigma is the one its perception measured (``info['inv_depth_sigma']``), else
        ``camera_inverse_depth_sigma``. The LiDAR's mount is not known here: its rays are taken from
        base_link, which for a small constant range sigma changes the noise little."""
        emap, ecfg = self.map, self.elevation_cfg
        view = cloud.depth_view
        upd_pts, upd_above = self._map_points(cloud, pts, above)
        base = np.array([robot_pose.x, robot_pose.y, robot_pose.z], dtype=np.float32)
        inv_sigma = float(cloud.info.get("inv_depth_sigma", ecfg.camera_inverse_depth_sigma))
        inv_sigma = max(inv_sigma, 1e-4)  # a fit that matched its points exactly is not noiseless
        camera = cloud.source == "mono"
        T = np.asarray(view.T_odom_cam) if camera and view is not None else None
        sensor = base if T is None else T[:3, 3].astype(np.float32)
        sensor_xy = (float(sensor[0]), float(sensor[1])) if camera else None

        def noise(index: np.ndarray) -> PointNoise:
            p = upd_pts[index]
            if not camera:
                sigma = lidar_range_sigma(len(p), ecfg.lidar_range_sigma)
            else:
                z = np.linalg.norm(p - base, axis=1) if T is None else optical_depth(p, T)
                sigma = mono_range_sigma(z, inv_sigma)
            return point_noise(p, sensor, sigma, height_sigma_min=ecfg.height_sigma_min)

        emap.fuse(upd_pts[:, :2], upd_above, upd_pts[:, 2] - upd_above, noise, cloud.t, sensor_xy=sensor_xy)
        if view is not None and ecfg.clear_seen_through:
            low = min(self.costmap_cfg.thresholds)
            cells, weight = free_space_evidence(
                emap, view, cloud.t, min_height=low, inverse_depth_sigma=inv_sigma
            )
            emap.fuse_free(cells, ecfg.free_sigma**2 / weight)
        return confident_heights(
            emap.layer("obstacle_height"),
            emap.layer("height_variance"),
            k=ecfg.confidence_k,
            max_sigma=ecfg.max_sigma,
        )

    def _near_robot(self, robot_pose: Pose3D) -> np.ndarray:
        """(ny, nx) bool of the local window: cell centres within the robot's stopping distance at its top
        speed plus one footprint length of the robot."""
        emap, r = self.map, self.robot
        reach = r.max_vel_forward**2 / (2.0 * r.max_acc_linear) + r.length
        ox, oy = emap.origin
        c = (np.arange(emap.n) + 0.5) * emap.resolution
        dx, dy = ox + c - robot_pose.x, oy + c - robot_pose.y
        return dx[None, :] ** 2 + dy[:, None] ** 2 <= reach * reach

    def _fuse(self, cloud: PointCloud, pts: np.ndarray, above: np.ndarray, robot_pose: Pose3D) -> np.ndarray:
        """Fuse the segmented points into the local elevation map; returns its obstacle heights (cells a
        camera has not confirmed yet are NaN, unknown)."""
        emap, ecfg = self.map, self.elevation_cfg
        camera = cloud.source == "mono"
        low = min(self.costmap_cfg.thresholds)
        view = cloud.depth_view
        upd_pts, upd_above = self._map_points(cloud, pts, above)
        emap.update(
            upd_pts[:, :2],
            upd_above,
            upd_pts[:, 2] - upd_above,
            cloud.t,
            streak_height=low,
            clear_updates=1 if camera else ecfg.lidar_clear_updates,
            sensor_xy=_sensor_xy(view, robot_pose) if camera else None,
        )
        if view is not None and ecfg.clear_seen_through:
            clear_seen_through(emap, view, cloud.t, min_height=low)
        heights = emap.layer("obstacle_height")
        confirm = ecfg.camera_confirm_updates
        if camera and confirm > 1:
            with np.errstate(invalid="ignore"):
                pending = (heights >= low) & (emap.layer("obstacle_streak") < confirm)
            heights[pending] = np.nan  # not yet confirmed: unknown to the costmaps and the global map
        return heights

    def _vegetation(
        self, cloud: PointCloud, pts: np.ndarray, above: np.ndarray, ground: np.ndarray, heights: np.ndarray
    ) -> np.ndarray:
        """Fuse the cloud's vegetation evidence; the local window's vegetation mask (ny, nx) bool."""
        emap = self.map
        if self.vegetation is None:
            g = self.global_map
            self.vegetation = VegetationMap(g.resolution, g.n, g.window_index)
        geom = WindowGeometry(emap.window_index, emap.n, emap.resolution)
        return observe(
            self.vegetation,
            cloud,
            points=pts,
            above=above,
            geom=geom,
            ground=ground,
            heights=heights,
            config=self.costmap_cfg.vegetation,
        )

    def update(self, cloud: PointCloud, robot_pose: Pose3D) -> MappingOutput:
        """Fuse one cloud (``cloud.points`` (N, 3) in odom) seen from ``robot_pose`` (base_link in odom)."""
        t_start = time.perf_counter()
        res = self.elevation_cfg.resolution
        self._follow(cloud, robot_pose)
        emap, gmap, ccfg = self.map, self.global_map, self.costmap_cfg
        pts = self._crop(np.asarray(cloud.points, dtype=np.float32).reshape(-1, 3))

        t0 = time.perf_counter()
        above, ground_mask, check = self._segment(pts, robot_pose)
        t1 = time.perf_counter()
        uncertain = None
        if self.elevation_cfg.fusion == "gaussian":
            heights, uncertain = self._fuse_gaussian(cloud, pts, above, robot_pose)
        else:
            heights = self._fuse(cloud, pts, above, robot_pose)
        ground = emap.layer("ground_height")
        veg = (
            self._vegetation(cloud, pts, above, ground, heights) if ccfg.vegetation_cost is not None else None
        )
        costed = heights if veg is None else np.where(veg, np.float32(0.0), heights)
        slope = slope_deg(ground, res) if ccfg.slope_cost else None
        merged = costed
        if slope is not None:
            with np.errstate(invalid="ignore"):
                steep = slope > self.robot.max_slope_deg
            merged = with_steep_as_obstacles(costed, steep, ccfg.thresholds[-1])
        gmap.merge(merged, emap.window_index, ccfg.global_merge, emap.layer("view_range"), vegetation=veg)
        t2 = time.perf_counter()

        raw = obstacle_costs(costed, ccfg.thresholds)
        if veg is not None:
            raw = with_vegetation_costs(raw, veg, ccfg.vegetation_cost)
        if uncertain is not None and ccfg.uncertain_near_lethal:
            raw[uncertain & self._near_robot(robot_pose)] = LETHAL
        if slope is not None:
            raw = with_slope_costs(raw, slope_costs(slope, self.robot.max_slope_deg, ccfg.slope_max_cost))
        local_inflated = finalize_unknown(inflate(raw, res, ccfg, self._inscribed), ccfg.unknown_cost)
        global_inflated = finalize_unknown(gmap.inflated_costs(ccfg, self._inscribed), ccfg.unknown_cost)
        t3 = time.perf_counter()

        frame = cloud.frame
        return MappingOutput(
            t=cloud.t,
            local=self._costmap(cloud.t, frame, raw, emap.origin),
            local_inflated=self._costmap(cloud.t, frame, local_inflated, emap.origin),
            global_=self._costmap(cloud.t, frame, global_inflated, gmap.origin),
            obstacle_height=heights,
            ground_height=ground,
            points=pts,
            ground_mask=ground_mask,
            cloth=self._cloth,
            ground_check=check,
            global_view_range=gmap.view_range.copy(),
            vegetation=veg,
            timings={
                "csf": (t1 - t0) * 1e3,
                "map": (t2 - t1) * 1e3,
                "costmap": (t3 - t2) * 1e3,
                "total": (t3 - t_start) * 1e3,
            },
        )
