"""How right the local costmap is along a drive, against the world's true obstacle geometry.

Two figures, from the local costmap (the fused map the local planner drives on) sampled every
``sample_dt`` seconds of an episode:

- ``false_lethal_frac``: of the lethal cells, the share with no world obstacle within ``near_m`` of the
  cell's square. Every obstacle of the world counts here (solids, tree crowns, grass volumes): a crown or a
  grass patch mapped lethal is an obstacle the map saw, not a phantom.
- ``missed_obstacle_frac``: of the cells holding a solid world obstacle (cube, box, wall, trunk, rock) that
  the sensor saw, the share that is not lethal (free, graded or unknown alike: marking a cell unknown does
  not hide an obstacle from this figure). A cell holds the obstacle when its square overlaps the
  obstacle's footprint; "seen" is exact visibility, not a field-of-view model: the cell also holds a true
  return of the robot's own sensor (a simulated LiDAR point, or a camera pixel's true depth within the mono
  pipeline's range) that hit a solid surface clearly above the lethal height, in the last
  ``seen_window_s`` seconds before the map's cloud; the cells must lie inside the local map. (A LiDAR
  point's range noise moves some hits across a cell boundary: such a hit in a cell the footprint does not
  overlap is no obstacle cell.)

The world's obstacles come from the world file (``stack.worlds``), the hits from the sensor messages'
ground-truth labels; the observer only reads what the stages publish, so an episode's outcome does not
change. The costmap's frame is taken as the world's (exact with ``localization.kind: truth``; with the
EKF the figures include the odometry frame's drift).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from stack.core.messages import LETHAL, SOLID_CLASSES, CameraFrame, Costmap, LidarScan
from stack.runtime.observer import RunnerObserver
from stack.worlds import World
from stack.worlds.rasterize import OccupancyGrid, rasterize_colliders

#: A lethal cell with no obstacle of the world within this distance of its square is a false one (m).
NEAR_M = 0.5
#: A hit counts as a solid obstacle's only this far above the lethal height (m), so the figure does not
#: hinge on a few centimetres of ground-filter error on an obstacle barely as high as the threshold.
HIT_MARGIN_M = 0.1
#: Every camera pixel of this stride (in both directions) is a hit sample (a 640 x 360 frame: 57 600).
CAMERA_STRIDE = 2
#: A cell overlaps a footprint when one of its SUBCELLS x SUBCELLS sub-cell centres lies inside it (a
#: footprint that only touches the cell's edge does not make it an obstacle cell).
SUBCELLS = 5
#: The world's raster is grown by this much beyond its terrain (the arena walls stick out of it) (m).
_PAD_M = 5.0


@dataclass(frozen=True)
class MapCounts:
    """Cell counts of one or more costmap samples (see the module docstring)."""

    lethal: int = 0
    false_lethal: int = 0
    seen_obstacle: int = 0
    missed_obstacle: int = 0

    def __add__(self, other: MapCounts) -> MapCounts:
        return MapCounts(
            self.lethal + other.lethal,
            self.false_lethal + other.false_lethal,
            self.seen_obstacle + other.seen_obstacle,
            self.missed_obstacle + other.missed_obstacle,
        )

    @property
    def false_lethal_frac(self) -> float | None:
        """Share of the lethal cells that are false (None without a lethal cell)."""
        return self.false_lethal / self.lethal if self.lethal else None

    @property
    def missed_obstacle_frac(self) -> float | None:
        """Share of the seen obstacle cells that are not lethal (None without a seen obstacle cell)."""
        return self.missed_obstacle / self.seen_obstacle if self.seen_obstacle else None

    def as_dict(self) -> dict[str, Any]:
        """Counts and fractions, as an episode record's ``map_quality`` entries."""
        frac = {
            "false_lethal_frac": self.false_lethal_frac,
            "missed_obstacle_frac": self.missed_obstacle_frac,
        }
        return {
            "lethal_cells": self.lethal,
            "false_lethal_cells": self.false_lethal,
            "seen_obstacle_cells": self.seen_obstacle,
            "missed_obstacle_cells": self.missed_obstacle,
            **{k: None if v is None else round(v, 4) for k, v in frac.items()},
        }


def pooled(records: list[dict[str, Any]]) -> MapCounts:
    """The sum of episode records' ``map_quality`` counts (records without them are skipped)."""
    total = MapCounts()
    for r in records:
        if r:
            total += MapCounts(
                r["lethal_cells"],
                r["false_lethal_cells"],
                r["seen_obstacle_cells"],
                r["missed_obstacle_cells"],
            )
    return total


class WorldTruth:
    """The world's obstacles on a costmap's cell lattice (same resolution, same cell boundaries as the
    costmap it was built for): ``near`` marks the cells whose square lies within ``near_m`` of any obstacle
    footprint (solids, crowns, grass), ``solid`` those whose square overlaps a solid's footprint."""

    def __init__(self, world: World, resolution: float, phase: tuple[float, float], near_m: float) -> None:
        xmin, xmax, ymin, ymax = world.extent()
        x0 = phase[0] + math.floor((xmin - _PAD_M - phase[0]) / resolution) * resolution
        y0 = phase[1] + math.floor((ymin - _PAD_M - phase[1]) / resolution) * resolution
        nx = math.ceil((xmax + _PAD_M - x0) / resolution)
        ny = math.ceil((ymax + _PAD_M - y0) / resolution)
        extent = (x0, x0 + nx * resolution, y0, y0 + ny * resolution)
        self.resolution = resolution
        self.phase = phase
        self.near: OccupancyGrid = rasterize_colliders(
            world, resolution, extent=extent, include=("solid", "crown", "grass"), margin=near_m
        )
        k = SUBCELLS
        fine = rasterize_colliders(
            world, resolution / k, extent=extent, include=("solid",), coverage="center"
        )
        occ = np.zeros((ny * k, nx * k), bool)
        h, w = min(ny * k, fine.shape[0]), min(nx * k, fine.shape[1])
        occ[:h, :w] = fine.occupied[:h, :w]
        self.solid = OccupancyGrid(
            occupied=occ.reshape(ny, k, nx, k).any(axis=(1, 3)), origin=(x0, y0), resolution=resolution
        )

    @classmethod
    def for_costmap(cls, world: World, costmap: Costmap, near_m: float = NEAR_M) -> WorldTruth:
        """The truth on ``costmap``'s lattice."""
        return cls(world, costmap.resolution, lattice_phase(costmap), near_m)

    def fits(self, costmap: Costmap) -> bool:
        """Whether ``costmap`` lies on this truth's lattice."""
        if abs(costmap.resolution - self.resolution) > 1e-9:
            return False
        phase = lattice_phase(costmap)
        return all(_same_phase(a, b, self.resolution) for a, b in zip(phase, self.phase, strict=True))


def lattice_phase(costmap: Costmap) -> tuple[float, float]:
    """The costmap origin modulo its resolution (m): maps on one lattice share it."""
    r = costmap.resolution
    return (float(costmap.origin[0] % r), float(costmap.origin[1] % r))


def _same_phase(a: float, b: float, r: float) -> bool:
    d = abs(a - b) % r
    return min(d, r - d) < 1e-6


def cell_centres(costmap: Costmap, ij: np.ndarray) -> np.ndarray:
    """(N, 2) odom centres of the (N, 2) [row, col] cells of ``costmap``."""
    ox, oy = costmap.origin
    r = costmap.resolution
    return np.stack([ox + (ij[:, 1] + 0.5) * r, oy + (ij[:, 0] + 0.5) * r], axis=1)


def count_errors(costmap: Costmap, truth: WorldTruth, seen_xy: np.ndarray) -> MapCounts:
    """The counts of one costmap sample. ``seen_xy``: (M, 2) odom x, y of the sensor's hits on solid
    surfaces: a cell of the map that holds one and overlaps a solid footprint is a seen obstacle cell (one
    or many hits alike; hits outside the map are ignored)."""
    lethal = np.argwhere(costmap.data == LETHAL)
    near = truth.near.is_occupied(cell_centres(costmap, lethal)) if len(lethal) else np.zeros(0, bool)
    seen = np.zeros(0, np.intp)
    if len(seen_xy):
        ij = costmap.world_to_cell(np.asarray(seen_xy, dtype=float))
        ij = ij[costmap.in_bounds(ij)]
        # each cell once: a mask over the map's cells (a sort of the many hits costs far more)
        hit = np.zeros(costmap.data.size, dtype=bool)
        hit[ij[:, 0] * costmap.data.shape[1] + ij[:, 1]] = True
        flat = np.flatnonzero(hit)
        ij = np.stack(np.divmod(flat, costmap.data.shape[1]), axis=1)
        seen = flat[truth.solid.is_occupied(cell_centres(costmap, ij))]
    missed = costmap.data.reshape(-1)[seen] != LETHAL
    return MapCounts(len(lethal), int(np.count_nonzero(~near)), len(seen), int(np.count_nonzero(missed)))


def solid_hits(
    points: np.ndarray, labels: np.ndarray | None, world: World, *, min_height: float
) -> np.ndarray:
    """(K, 2) odom x, y of the (N, 3) odom sensor hits whose ground-truth label is a solid class and which
    lie more than ``min_height`` above the world's true terrain; none without labels."""
    if labels is None or len(points) == 0:
        return np.zeros((0, 2))
    p = np.asarray(points, dtype=float)[np.isin(labels, SOLID_CLASSES)]
    if len(p) == 0:
        return np.zeros((0, 2))
    high = p[:, 2] - world.ground_height(p[:, 0], p[:, 1]) > min_height
    return p[high, :2]


def scan_hits(scan: LidarScan, world: World, *, min_height: float) -> np.ndarray:
    """:func:`solid_hits` of a LiDAR scan (its points moved to odom by the scan's sensor pose)."""
    if scan.sensor_pose is None or scan.labels is None:
        return np.zeros((0, 2))
    T = scan.sensor_pose.matrix()
    pts = np.asarray(scan.points, dtype=float) @ T[:3, :3].T + T[:3, 3]
    return solid_hits(pts, scan.labels, world, min_height=min_height)


def frame_hits(frame: CameraFrame, world: World, *, min_height: float, max_depth: float) -> np.ndarray:
    """:func:`solid_hits` of a camera frame's true depth (pixels within ``max_depth``, every
    ``CAMERA_STRIDE``-th); none when the frame carries no true depth or labels."""
    if frame.depth is None or frame.labels is None or frame.sensor_pose is None:
        return np.zeros((0, 2))
    from stack.perception.mono.backproject import backproject

    solid = np.isin(frame.labels, SOLID_CLASSES)
    pts, idx = backproject(
        frame.depth,
        frame.intrinsics,
        frame.sensor_pose.matrix(),
        max_depth=max_depth,
        stride=CAMERA_STRIDE,
        valid=solid,
    )
    return solid_hits(pts, frame.labels.reshape(-1)[idx], world, min_height=min_height)


@dataclass
class MapQuality(RunnerObserver):
    """A runner observer measuring the local costmap against ``world`` (module docstring).

    ``sensor``: whose returns define "seen" (the episode's perception: LiDAR scans or camera frames);
    ``lethal_height``: the costmap's lethal threshold (m); ``max_depth``: the camera's range (the mono
    pipeline's max depth, m); ``sample_dt``: seconds between costmap samples; ``seen_window_s``: how
    recent a hit must be to count."""

    world: World
    sensor: Literal["lidar", "camera"]
    lethal_height: float
    max_depth: float = 20.0
    sample_dt: float = 1.0
    seen_window_s: float = 2.0
    near_m: float = NEAR_M
    samples: int = 0
    counts: MapCounts = MapCounts()
    _hits: list[tuple[float, np.ndarray]] = field(default_factory=list)
    _truth: WorldTruth | None = None
    _next_sample: float = -math.inf

    def on_publish(self, topic: str, value: Any, t: float) -> None:
        min_h = self.lethal_height + HIT_MARGIN_M
        if topic == "scan" and self.sensor == "lidar":
            self._add(value.t, scan_hits(value, self.world, min_height=min_h))
        elif topic == "frame" and self.sensor == "camera":
            self._add(value.t, frame_hits(value, self.world, min_height=min_h, max_depth=self.max_depth))
        elif topic == "map" and t >= self._next_sample - 1e-9:
            self._next_sample = t + self.sample_dt
            self.sample(value.local)

    def _add(self, t: float, xy: np.ndarray) -> None:
        self._hits = [(s, h) for s, h in self._hits if s > t - self.seen_window_s - 1.0]
        self._hits.append((t, xy))

    def sample(self, costmap: Costmap) -> MapCounts:
        """Count one costmap against the hits up to its cloud's time; returns this sample's counts."""
        if self._truth is None or not self._truth.fits(costmap):
            self._truth = WorldTruth.for_costmap(self.world, costmap, self.near_m)
        recent = [h for s, h in self._hits if costmap.t - self.seen_window_s < s <= costmap.t + 1e-9]
        seen = np.concatenate(recent) if recent else np.zeros((0, 2))
        c = count_errors(costmap, self._truth, seen)
        self.samples += 1
        self.counts += c
        return c

    def record(self) -> dict[str, Any]:
        """The episode's ``map_quality`` record: samples, pooled counts and fractions."""
        return {"samples": self.samples, **self.counts.as_dict()}
