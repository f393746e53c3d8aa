"""Small costmap helpers for the planners: Nav2-style inflation of an occupancy grid (ground-truth costmaps
for tests and benchmarks, independent of the mapping stage) and footprint collision checks."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from stack.core.distance import RADIUS_EPS, exact_distance_cells
from stack.core.messages import INSCRIBED, LETHAL, Costmap
from stack.core.robot import RobotModel


def inflated_costmap(
    occupied: np.ndarray,
    resolution: float,
    origin: tuple[float, float],
    *,
    inscribed_radius: float | None = None,
    inflation_radius: float = 2.0,
    cost_scaling_factor: float = 3.0,
    t: float = 0.0,
    frame: str = "odom",
) -> Costmap:
    """Nav2 inflation of a boolean grid (ny, nx): 254 on obstacles, 253 within ``inscribed_radius`` (m;
    default: the default robot's), ``252 * exp(-cost_scaling_factor * (d - inscribed_radius))`` out to
    ``inflation_radius``, 0 beyond."""
    if inscribed_radius is None:
        inscribed_radius = RobotModel().inscribed_radius
    occ = np.asarray(occupied, dtype=bool)
    data = np.zeros(occ.shape, dtype=np.uint8)
    if occ.any():
        d = ndimage.distance_transform_edt(~occ) * resolution
        graded = 252.0 * np.exp(-cost_scaling_factor * np.maximum(d - inscribed_radius, 0.0))
        graded[d > inflation_radius] = 0.0
        data = np.clip(np.round(graded), 0, 252).astype(np.uint8)
        data[d <= inscribed_radius] = INSCRIBED
        data[occ] = LETHAL
    return Costmap(
        t=t, frame=frame, data=data, resolution=float(resolution), origin=(float(origin[0]), float(origin[1]))
    )


def footprint_collides(
    costmap: Costmap, poses: np.ndarray, samples: np.ndarray, *, threshold: int = LETHAL
) -> np.ndarray:
    """(N,) bool: whether the footprint ``samples`` (K, 2) (``RobotModel.footprint_samples``) at each pose
    (N, 3) x, y, yaw touches a cell with cost >= ``threshold`` other than unknown (cells outside the map are
    free)."""
    poses = np.atleast_2d(np.asarray(poses, dtype=float))
    c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
    x = poses[:, 0:1] + c * samples[None, :, 0] - s * samples[None, :, 1]
    y = poses[:, 1:2] + s * samples[None, :, 0] + c * samples[None, :, 1]
    ij = costmap.world_to_cell(np.stack([x.ravel(), y.ravel()], axis=1))
    ok = costmap.in_bounds(ij)
    vals = np.zeros(len(ij), dtype=np.uint8)
    vals[ok] = costmap.data[ij[ok, 0], ij[ok, 1]]
    hit = (vals >= threshold) & (vals != 255)
    return hit.reshape(len(poses), -1).any(axis=1)


def relax_doubtful(
    costmap: Costmap, doubtful: np.ndarray, inscribed_radius: float, *, cost: int = 252
) -> Costmap | None:
    """A copy of the inflated ``costmap`` in which the lethal cells marked ``doubtful`` (ny, nx) bool, and
    the inscribed cells they alone make impassable, cost ``cost`` (passable, expensive); lethal cells not
    marked keep their lethal cell and inscribed disc (``inscribed_radius``, m). None when no lethal cell is
    doubtful (nothing to relax)."""
    data = costmap.data
    lethal = data == LETHAL
    soft = lethal & np.asarray(doubtful, dtype=bool)
    if not soft.any():
        return None
    hard = lethal & ~soft
    out = data.copy()
    relax = (data == INSCRIBED) | soft
    if hard.any():
        # the mapping's inflation puts 253 at d <= inscribed_radius + RADIUS_EPS of a lethal cell
        near_hard = exact_distance_cells(~hard) * costmap.resolution <= inscribed_radius + RADIUS_EPS
        relax &= ~near_hard
    out[relax] = np.uint8(cost)
    return Costmap(
        t=costmap.t, frame=costmap.frame, data=out, resolution=costmap.resolution, origin=costmap.origin
    )
