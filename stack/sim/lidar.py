"""Simulated rotating LiDAR: a fixed ray pattern cast from the sensor pose, with noise and dropout."""

from __future__ import annotations

import numpy as np

from stack.core import LidarScan, Pose3D
from stack.sim.config import GrassConfig, LidarConfig
from stack.sim.scene import Scene, rotate_directions


def lidar_directions(cfg: LidarConfig) -> np.ndarray:
    """Unit ray directions (channels * columns, 3) float32 in the sensor frame, row-major by channel.

    Channel 0 is the lowest elevation; column 0 looks along +x and azimuth grows counter-clockwise.
    """
    el = np.deg2rad(np.linspace(cfg.min_elevation_deg, cfg.max_elevation_deg, cfg.channels))
    az = 2.0 * np.pi * np.arange(cfg.columns) / cfg.columns
    E, A = np.meshgrid(el, az, indexing="ij")
    d = np.stack([np.cos(E) * np.cos(A), np.cos(E) * np.sin(A), np.sin(E)], axis=-1).reshape(-1, 3)
    return np.ascontiguousarray(d, dtype=np.float32)


class LidarModel:
    """Casts the precomputed pattern of ``cfg`` in ``scene`` and returns points in the sensor frame."""

    def __init__(self, cfg: LidarConfig, grass: GrassConfig) -> None:
        self.cfg = cfg
        self.grass = grass
        self.directions = lidar_directions(cfg)
        self._soa = np.ascontiguousarray(self.directions.T)
        self._elevations = np.deg2rad(np.linspace(cfg.min_elevation_deg, cfg.max_elevation_deg, cfg.channels))

    def grass_rays(self, scene: Scene, T_odom_sensor: np.ndarray) -> list[np.ndarray]:
        """Rays that may meet each grass box: the (channel, column) window of the box's bounding cone."""
        cfg = self.cfg
        R, o = T_odom_sensor[:3, :3], T_odom_sensor[:3, 3]
        radius = scene.grass.bounding_radius()
        step = 2.0 * np.pi / cfg.columns
        el_step = float(np.ptp(self._elevations)) / max(cfg.channels - 1, 1)
        everything = np.arange(cfg.channels * cfg.columns)
        out = []
        for g in range(scene.grass.count):
            rel = R.T @ (scene.grass.centre[g] - o)
            dist = float(np.linalg.norm(rel))
            if dist <= radius[g] * 1.0001:
                out.append(everything)
                continue
            theta = float(np.arcsin(radius[g] / dist))
            el = float(np.arcsin(rel[2] / dist))
            lo, hi = el - theta - el_step, el + theta + el_step
            ch = np.flatnonzero((self._elevations >= lo) & (self._elevations <= hi))
            if len(ch) == 0 or dist - radius[g] > cfg.max_range:
                out.append(everything[:0])
                continue
            if abs(el) + theta >= 0.5 * np.pi - 1e-6:
                cols = np.arange(cfg.columns)
            else:
                daz = float(np.arcsin(min(1.0, np.sin(theta) / np.cos(el))))
                az = float(np.arctan2(rel[1], rel[0]))
                j0 = int(np.floor((az - daz) / step)) - 1
                j1 = int(np.ceil((az + daz) / step)) + 1
                cols = np.unique(np.arange(j0, j1 + 1) % cfg.columns)
            out.append((ch[:, None] * cfg.columns + cols[None, :]).ravel())
        return out

    def scan(self, scene: Scene, T_odom_sensor: np.ndarray, t: float, rng: np.random.Generator) -> LidarScan:
        """One sweep (all rays at time ``t``; no motion distortion)."""
        cfg = self.cfg
        dirs = rotate_directions(self._soa, T_odom_sensor[:3, :3])
        rate = self.grass.lidar_return_per_m
        hits = scene.cast(
            T_odom_sensor[:3, 3],
            dirs,
            cfg.max_range,
            grass_rate=rate,
            rng=rng,
            grass_rays=self.grass_rays(scene, T_odom_sensor) if rate > 0.0 and scene.grass.count else None,
        )
        r = hits.distance
        if cfg.range_noise_std > 0.0:
            noise = rng.standard_normal(len(r), dtype=np.float32)
            noise *= np.float32(cfg.range_noise_std)
            r += noise
        keep = np.isfinite(r) & (r >= cfg.min_range) & (r <= cfg.max_range)
        if cfg.dropout_prob > 0.0:
            keep &= rng.random(len(r), dtype=np.float32) >= cfg.dropout_prob
        idx = np.flatnonzero(keep)
        points = np.take(self.directions, idx, axis=0)
        points *= np.take(r, idx)[:, None]
        return LidarScan(
            t=t,
            frame="lidar",
            points=points,
            labels=np.take(hits.label, idx),
            sensor_pose=Pose3D.from_matrix(T_odom_sensor),
        )
