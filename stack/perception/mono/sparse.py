"""Sparse metric depth points: STCD (simulation), external SLAM points, and a simulated VINS-like source."""

from __future__ import annotations

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from stack.core import CameraFrame, CameraIntrinsics, SparseDepthPoints


def _require_depth(frame: CameraFrame) -> np.ndarray:
    if frame.depth is None:
        raise ValueError("this sparse source needs the frame's ground-truth depth (simulation only)")
    return frame.depth


def stcd_points(
    frame: CameraFrame,
    *,
    max_corners: int = 150,
    quality_level: float = 0.01,
    min_distance: float = 30.0,
    max_depth: float = 20.0,
) -> SparseDepthPoints:
    """STCD as in the paper's simulation: Shi-Tomasi corners of the grey image
    (``goodFeaturesToTrack(maxCorners=150, qualityLevel=0.01, minDistance=30)``) with the ground-truth depth
    at each corner, kept if 0 < d < ``max_depth``."""
    depth = _require_depth(frame)
    grey = cv2.cvtColor(np.ascontiguousarray(frame.rgb), cv2.COLOR_RGB2GRAY)
    corners = cv2.goodFeaturesToTrack(
        grey, maxCorners=max_corners, qualityLevel=quality_level, minDistance=min_distance
    )
    if corners is None:
        return SparseDepthPoints(t=frame.t, uv=np.zeros((0, 2)), depth=np.zeros(0), source="stcd")
    uv = corners.reshape(-1, 2).astype(np.float64)
    cols = np.clip(np.rint(uv[:, 0]).astype(int), 0, depth.shape[1] - 1)
    rows = np.clip(np.rint(uv[:, 1]).astype(int), 0, depth.shape[0] - 1)
    d = depth[rows, cols].astype(np.float64)
    keep = np.isfinite(d) & (d > 0) & (d < max_depth)
    return SparseDepthPoints(t=frame.t, uv=uv[keep], depth=d[keep], source="stcd")


def external_points(
    t: float, uv: np.ndarray, depth: np.ndarray, *, source: str = "external"
) -> SparseDepthPoints:
    """Wrap SLAM points (e.g. VINS-Mono keyframe features): ``uv`` (N, 2) pixels, ``depth`` (N,) metres
    (z in the camera optical frame). Rows with non-finite values are dropped; shapes are checked."""
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    depth = np.asarray(depth, dtype=np.float64).reshape(-1)
    if len(uv) != len(depth):
        raise ValueError(f"uv has {len(uv)} rows but depth has {len(depth)}")
    ok = np.all(np.isfinite(uv), axis=1) & np.isfinite(depth)
    return SparseDepthPoints(t=t, uv=uv[ok], depth=depth[ok], source=source)


def project_points(
    t: float,
    points_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    *,
    max_depth: float = 20.0,
    source: str = "external",
) -> SparseDepthPoints:
    """Metric points (N, 3) in the camera optical frame (z forward) projected into the image: the points in
    front of the camera, inside the image and nearer than ``max_depth``, with their z as depth."""
    pts = np.asarray(points_cam, dtype=np.float64).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    z = pts[:, 2]
    front = (z > 1e-3) & (z < max_depth)
    pts, z = pts[front], z[front]
    k = intrinsics
    uv = np.column_stack([k.fx * pts[:, 0] / z + k.cx, k.fy * pts[:, 1] / z + k.cy])
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < k.width) & (uv[:, 1] >= 0) & (uv[:, 1] < k.height)
    return SparseDepthPoints(t=t, uv=uv[inside], depth=z[inside], source=source)


class VinsSimConfig(BaseModel):
    """A VINS-Mono-like sparse source built from ground truth, with the failure modes the EMA exists for."""

    model_config = ConfigDict(extra="forbid")

    max_points: int = Field(150, ge=1, le=2000, description="tracked features per frame")
    min_distance: float = Field(20.0, ge=1.0, le=200.0, description="minimum pixel spacing of features")
    max_depth: float = Field(
        20.0, gt=0.0, le=200.0, description="features beyond this depth are not triangulated (m)"
    )
    depth_noise_rel: float = Field(0.05, ge=0.0, le=1.0, description="relative std of each feature's depth")
    point_dropout: float = Field(
        0.2, ge=0.0, le=1.0, description="probability a feature is missing in a frame"
    )
    frame_dropout: float = Field(0.05, ge=0.0, le=1.0, description="probability of a lost frame (no points)")
    outlier_frac: float = Field(0.05, ge=0.0, le=1.0, description="fraction of features with a wrong depth")
    scale_jump_prob: float = Field(0.03, ge=0.0, le=1.0, description="per-frame probability of a scale jump")
    scale_jump_std: float = Field(0.25, ge=0.0, le=2.0, description="std of log(scale) of one jump")
    scale_recovery: float = Field(0.1, ge=0.0, le=1.0, description="per-frame pull of log(scale) back to 0")
    seed: int = Field(0, description="random seed")


class VinsSimulatedSource:
    """Stateful VINS-like source: metric depth of corner features, multiplied by a SLAM scale error that
    jumps now and then and slowly recovers, with noise, outliers, missing features and lost frames."""

    def __init__(self, config: VinsSimConfig | None = None) -> None:
        self.config = config or VinsSimConfig()
        self.rng = np.random.default_rng(self.config.seed)
        self.log_scale = 0.0

    def points(self, frame: CameraFrame) -> SparseDepthPoints:
        """Sparse points for one frame (``source='vins_sim'``; empty when the frame is lost)."""
        cfg = self.config
        self.log_scale *= 1.0 - cfg.scale_recovery
        if self.rng.random() < cfg.scale_jump_prob:
            self.log_scale += self.rng.normal(0.0, cfg.scale_jump_std)
        empty = SparseDepthPoints(t=frame.t, uv=np.zeros((0, 2)), depth=np.zeros(0), source="vins_sim")
        if self.rng.random() < cfg.frame_dropout:
            return empty
        base = stcd_points(
            frame, max_corners=cfg.max_points, min_distance=cfg.min_distance, max_depth=cfg.max_depth
        )
        n = len(base.depth)
        if n == 0:
            return empty
        keep = self.rng.random(n) >= cfg.point_dropout
        d = base.depth * np.exp(self.log_scale) * (1.0 + cfg.depth_noise_rel * self.rng.standard_normal(n))
        out = self.rng.random(n) < cfg.outlier_frac
        d[out] = self.rng.uniform(0.5, cfg.max_depth, size=int(out.sum()))
        keep &= d > 0
        return SparseDepthPoints(t=frame.t, uv=base.uv[keep], depth=d[keep], source="vins_sim")
