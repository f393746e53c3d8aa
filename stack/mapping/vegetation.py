"""Traversable vegetation: which obstacle cells are high grass the robot may drive through.

Evidence from :mod:`stack.mapping.vegetation_evidence` is accumulated per cell on a fixed lattice in odom
(the global map's), with exponential forgetting, and classified into a vegetation mask for the costmaps.
A cell is vegetation only when one sensor says so (LiDAR: rays pass through its volume; camera: its points
are green *and* scattered through the volume) and nothing vetoes it:

- a cell taller than ``max_height``, and every cell within ``tall_radius`` of one: a conifer's crown rises
  metres above the tallest grass, and its skirt (the lowest branches, within reach of the robot's body) lies
  within a couple of metres of its taller part;
- every cell within ``solid_radius`` of a solid cell (LiDAR rays stop there; camera points are not green):
  a rock inside a grass patch keeps its own cells and the mixed cells at its edge lethal.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy import ndimage

from stack.core.messages import UNKNOWN, PointCloud
from stack.mapping.vegetation_evidence import (
    MOMENTS,
    WindowGeometry,
    green_counts,
    lidar_evidence,
    point_moments,
    scatter_saliency,
)

#: The evidence a :class:`VegetationMap` accumulates per cell: LiDAR returns and ray crossings of the
#: occupied volume, camera points with a colour and the green ones among them (all, and those from which
#: a crown's tall part would have been in view), and the point moments
#: (:data:`~stack.mapping.vegetation_evidence.MOMENTS`, both sensors).
EVIDENCE = ("hits", "crossings", "coloured", "green", "verified", "verified_green", *MOMENTS)


class VegetationConfig(BaseModel):
    """The traversable-vegetation classifier (used when ``mapping.costmap.vegetation_cost`` is set)."""

    model_config = ConfigDict(extra="forbid")

    band_bottom: float = Field(
        0.15,
        ge=0.0,
        le=2.0,
        description="a cell's obstacle volume starts this far above the ground (m): returns and ray "
        "crossings below it are ground, not vegetation evidence",
    )
    min_rays: float = Field(
        40.0,
        ge=1.0,
        le=10000.0,
        description="LiDAR: a cell needs at least this much accumulated evidence (returns + crossings of "
        "its volume) before it is classified either way",
    )
    min_solid_evidence: float = Field(
        10.0,
        ge=1.0,
        le=10000.0,
        description="a cell is judged solid (a veto) on less evidence than vegetation needs: this many "
        "returns + crossings (LiDAR) or points (camera, and for the scatter)",
    )
    min_penetrability: float = Field(
        0.5,
        ge=0.0,
        le=1.0,
        description="LiDAR: vegetation when crossings / (returns + crossings) of the cell's occupied volume "
        "reaches this",
    )
    solid_penetrability: float = Field(
        0.1,
        ge=0.0,
        le=1.0,
        description="LiDAR: a cell with enough evidence and a penetrability at or below this is solid (it "
        "vetoes vegetation within solid_radius)",
    )
    min_points: float = Field(
        20.0,
        ge=1.0,
        le=100000.0,
        description="a cell needs at least this many accumulated points in its volume for its scatter (and, "
        "for a camera, its green fraction) to count",
    )
    min_excess_green: float = Field(
        0.25,
        ge=-2.0,
        le=2.0,
        description="camera: a point is green when the excess-green index 2g - r - b of its pixel's "
        "chromaticity reaches this (simulator: terrain 0.05, rock 0.0, trunk -0.03, grass 0.50, crown 0.64)",
    )
    min_green_fraction: float = Field(
        0.9, ge=0.0, le=1.0, description="camera: vegetation needs at least this fraction of green points"
    )
    solid_green_fraction: float = Field(
        0.5,
        ge=0.0,
        le=1.0,
        description="camera: a cell with enough points and a green fraction below this is solid",
    )
    min_scatter: float = Field(
        0.03,
        ge=0.0,
        le=1.0,
        description="LiDAR: vegetation needs the cell's points to fill a volume: the smallest over the "
        "largest eigenvalue of their covariance reaches this (simulator, one scan at 0.5 m cells: grass "
        "median 0.05, rock 0.007, crown 0.001)",
    )
    solid_scatter: float = Field(
        0.002,
        ge=0.0,
        le=1.0,
        description="LiDAR: a cell with enough points whose scatter is at or below this lies on a surface: "
        "solid (it vetoes vegetation within solid_radius)",
    )
    camera_vegetation: bool = Field(
        False,
        description="camera evidence may classify a cell as vegetation (else it only vetoes: non-green "
        "cells are solid). Off by default: from a grid of fresh views of the simulator's hard world a "
        "monocular cloud still makes cells of low crowns (their lower branches green and scattered, their "
        "top out of view), of rocks and of a wall edge vegetation",
    )
    camera_min_scatter: float = Field(
        0.003,
        ge=0.0,
        le=1.0,
        description="camera: the scatter a green cell needs (a monocular cloud's depth noise thickens every "
        "surface, so scatter separates less than with a LiDAR; the crown's height does the rest)",
    )
    min_height: float = Field(
        0.6,
        ge=0.0,
        le=5.0,
        description="a cell whose obstacle is lower than this (m above ground) is never vegetation: a rock's "
        "low edge hidden in grass reads as penetrable, and a low obstacle is cheap to avoid",
    )
    max_height: float = Field(
        2.5,
        ge=0.0,
        le=20.0,
        description="a cell whose obstacle is taller than this (m above ground) is never vegetation",
    )
    tall_radius: float = Field(
        2.0,
        ge=0.0,
        le=10.0,
        description="no cell within this distance (m) of a cell taller than max_height is vegetation",
    )
    solid_radius: float = Field(
        1.0,
        ge=0.0,
        le=5.0,
        description="no cell within this distance (m) of a solid cell is vegetation",
    )
    memory: float = Field(
        0.8,
        ge=0.0,
        lt=1.0,
        description="weight of a cell's past evidence at each new observation of it (exponential forgetting)",
    )
    ray_stride: int = Field(
        1, ge=1, le=64, description="LiDAR: every n-th ray is traced for crossings (bounds the cost)"
    )


def _disc(radius: float, resolution: float) -> np.ndarray:
    """Boolean disc structuring element of ``radius`` m at ``resolution`` (always at least the centre)."""
    r = int(math.floor(radius / resolution + 1e-9))
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    return (xx * xx + yy * yy) * resolution * resolution <= radius * radius + 1e-9


def _near(mask: np.ndarray, radius: float, resolution: float) -> np.ndarray:
    """Cells within ``radius`` m (centre to centre) of a True cell of ``mask``."""
    if not mask.any():
        return mask
    return ndimage.binary_dilation(mask, structure=_disc(radius, resolution))


def classify(
    heights: np.ndarray, resolution: float, config: VegetationConfig, evidence: dict[str, np.ndarray]
) -> np.ndarray:
    """(ny, nx) bool vegetation mask of the obstacle cells of ``heights`` (ny, nx, m above ground, NaN
    unknown) from accumulated ``evidence`` (ny, nx) layers named as :data:`EVIDENCE` (a missing one counts
    as no evidence)."""
    h = np.asarray(heights, dtype=np.float64)
    zero = np.zeros(h.shape)
    ev = {k: np.asarray(evidence.get(k, zero), dtype=np.float64) for k in EVIDENCE}
    with np.errstate(invalid="ignore"):
        obstacle = np.isfinite(h) & (h >= max(config.band_bottom, config.min_height))
        tall = np.isfinite(h) & (h > config.max_height)
        moments = {k: ev[k] for k in MOMENTS}
        scatter = scatter_saliency(moments, config.min_points)
        flat = scatter_saliency(moments, config.min_solid_evidence) <= config.solid_scatter
    total = ev["hits"] + ev["crossings"]
    rays = total >= config.min_rays
    pen = ev["crossings"] / np.maximum(total, 1e-9)
    green = ev["green"] / np.maximum(ev["coloured"], 1e-9)
    verified = ev["verified"] >= config.min_points
    verified_green = ev["verified_green"] / np.maximum(ev["verified"], 1e-9)
    with np.errstate(invalid="ignore"):
        candidate = rays & (pen >= config.min_penetrability) & (scatter >= config.min_scatter)
        candidate |= (
            config.camera_vegetation
            & verified
            & (verified_green >= config.min_green_fraction)
            & (green >= config.min_green_fraction)
            & (scatter >= config.camera_min_scatter)
        )
    some_rays = total >= config.min_solid_evidence
    solid = some_rays & ((pen <= config.solid_penetrability) | flat)
    solid |= (ev["coloured"] >= config.min_solid_evidence) & (green < config.solid_green_fraction)
    veto = tall | _near(tall, config.tall_radius, resolution) | _near(solid, config.solid_radius, resolution)
    return candidate & obstacle & ~veto


def with_vegetation_costs(raw: np.ndarray, vegetation: np.ndarray, cost: int) -> np.ndarray:
    """The raw costmap ``raw`` (ny, nx) uint8 with its known ``vegetation`` cells set to ``cost`` (their
    obstacle heights were already taken out of ``raw``, so the cell holds the terrain's own cost)."""
    out = np.array(raw, dtype=np.uint8, copy=True)
    take = vegetation & (out != UNKNOWN)
    out[take] = np.maximum(out[take], np.uint8(cost))
    return out


class VegetationMap:
    """Accumulated per-cell vegetation evidence (:data:`EVIDENCE`) on a fixed square of ``n`` x ``n`` cells
    of ``resolution`` m in odom whose cell (0, 0) has absolute lattice index ``window_index`` (the global
    map's square); cells outside it hold none.

    Each update multiplies the evidence of the cells it observed by ``memory`` and adds the new evidence.
    """

    def __init__(self, resolution: float, n: int, window_index: tuple[int, int]):
        self.resolution = float(resolution)
        self.n = int(n)
        self._k0 = (int(window_index[0]), int(window_index[1]))
        self._grid = {name: np.zeros((self.n, self.n), dtype=np.float32) for name in EVIDENCE}

    def _window(self, geom: WindowGeometry) -> tuple[tuple[slice, slice], tuple[slice, slice]] | None:
        """(slices into this grid, slices into the local window) of their overlap, or None."""
        gx0, gy0 = self._k0
        lx0, ly0 = geom.k0
        x0, x1 = max(lx0, gx0), min(lx0 + geom.n, gx0 + self.n)
        y0, y1 = max(ly0, gy0), min(ly0 + geom.n, gy0 + self.n)
        if x0 >= x1 or y0 >= y1:
            return None
        return (
            (slice(y0 - gy0, y1 - gy0), slice(x0 - gx0, x1 - gx0)),
            (slice(y0 - ly0, y1 - ly0), slice(x0 - lx0, x1 - lx0)),
        )

    def add(self, geom: WindowGeometry, memory: float, evidence: dict[str, np.ndarray]) -> None:
        """Fuse one cloud's ``evidence``: local-window layers (ny, nx) named as :data:`EVIDENCE`. The
        cells where any of them is positive were observed: their stored evidence is first multiplied by
        ``memory``."""
        unknown = set(evidence) - set(EVIDENCE)
        if unknown:
            raise KeyError(f"unknown vegetation evidence {sorted(unknown)}; fields: {', '.join(EVIDENCE)}")
        win = self._window(geom)
        if win is None or not evidence:
            return
        g, loc = win
        observed = np.zeros(self._grid["n"][g].shape, dtype=bool)
        for value in evidence.values():
            observed |= value[loc] > 0
        for name in EVIDENCE:
            dst = self._grid[name][g]
            dst[observed] *= memory
            if name in evidence:
                dst[observed] += evidence[name][loc][observed]

    def local(self, geom: WindowGeometry) -> dict[str, np.ndarray]:
        """The evidence on the local window: (ny, nx) float32 layers by name (0 outside this grid)."""
        win = self._window(geom)
        out = {}
        for name, grid in self._grid.items():
            layer = np.zeros((geom.n, geom.n), dtype=np.float32)
            if win is not None:
                layer[win[1]] = grid[win[0]]
            out[name] = layer
        return out


def observe(
    vmap: VegetationMap,
    cloud: PointCloud,
    *,
    points: np.ndarray,
    above: np.ndarray,
    geom: WindowGeometry,
    ground: np.ndarray,
    heights: np.ndarray,
    config: VegetationConfig,
) -> np.ndarray:
    """Fuse one cloud's evidence into ``vmap`` and return the local window's vegetation mask (ny, nx).

    ``points`` (N, 3) / ``above`` (N,): the cloud's cropped points and their heights above the cloth;
    ``ground`` / ``heights`` (ny, nx): the window's ground-height and obstacle-height layers after the
    update. A LiDAR cloud needs its ``sensor_origin``, a camera cloud its depth view with the image; a
    cloud without either adds no evidence (the cells keep what they had)."""
    band = config.band_bottom
    evidence: dict[str, np.ndarray] = {}
    if cloud.source == "lidar" and cloud.sensor_origin is not None:
        hits, crossings = lidar_evidence(
            points, above, cloud.sensor_origin, geom, ground, band_bottom=band, stride=config.ray_stride
        )
        evidence = {"hits": hits, "crossings": crossings}
    elif cloud.source == "mono" and cloud.depth_view is not None and cloud.depth_view.rgb is not None:
        evidence = green_counts(
            points,
            above,
            cloud.depth_view,
            geom,
            band_bottom=band,
            min_excess_green=config.min_excess_green,
            max_height=config.max_height,
            tall_radius=config.tall_radius,
        )
    if evidence:
        evidence.update(point_moments(points, above, geom, band_bottom=band))
        vmap.add(geom, config.memory, evidence)
    return classify(heights, geom.resolution, config, vmap.local(geom))
