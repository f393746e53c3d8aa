"""Obstacles for the TEB from the local costmap: a signed distance field of the lethal cells (bilinear, with
its analytic gradient) in a window around the robot, and the lethal cells clustered into obstacle groups for
the homotopy classes. The cost of a pose then never grows with the number of obstacle cells.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from stack.core.distance import exact_distance_cells
from stack.core.messages import LETHAL, Costmap

_FAR = 50.0  # m, distance reported where no obstacle is in the window


@dataclass(frozen=True)
class ObstacleField:
    """Signed distance (m) to the nearest lethal cell (negative inside) on the cell centres of a window.

    ``sdf``: (ny, nx) float; ``origin``: lower-left corner of the window (m); ``reps``: (M, 2) one point
    inside each obstacle cluster (for H-signatures); ``centroids`` (M, 2) and ``radii`` (M,) (m) of clusters.
    """

    sdf: np.ndarray
    origin: tuple[float, float]
    resolution: float
    reps: np.ndarray
    centroids: np.ndarray
    radii: np.ndarray

    def query(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Distances and gradients at points ``xy`` (..., 2): returns (d, dd/dx, dd/dy), each (...)."""
        ny, nx = self.sdf.shape
        u = (xy[..., 0] - self.origin[0]) / self.resolution - 0.5
        v = (xy[..., 1] - self.origin[1]) / self.resolution - 0.5
        j0 = np.clip(np.floor(u).astype(np.intp), 0, max(nx - 2, 0))
        i0 = np.clip(np.floor(v).astype(np.intp), 0, max(ny - 2, 0))
        fx = np.clip(u - j0, 0.0, 1.0)
        fy = np.clip(v - i0, 0.0, 1.0)
        s = self.sdf
        j1 = np.minimum(j0 + 1, nx - 1)
        i1 = np.minimum(i0 + 1, ny - 1)
        v00, v01, v10, v11 = s[i0, j0], s[i0, j1], s[i1, j0], s[i1, j1]
        a = v00 + fx * (v01 - v00)
        b = v10 + fx * (v11 - v10)
        d = a + fy * (b - a)
        inside = (u >= 0) & (u <= nx - 1) & (v >= 0) & (v <= ny - 1)
        gx = np.where(inside, ((1 - fy) * (v01 - v00) + fy * (v11 - v10)) / self.resolution, 0.0)
        gy = np.where(inside, (b - a) / self.resolution, 0.0)
        return d, gx, gy

    def distance(self, xy: np.ndarray) -> np.ndarray:
        """Signed distance only, (...) for points (..., 2)."""
        return self.query(xy)[0]


def build_obstacle_field(
    costmap: Costmap,
    robot_xy: tuple[float, float],
    robot_yaw: float,
    radius: float,
    *,
    behind_dist: float = 1.5,
    threshold: int = LETHAL,
) -> ObstacleField:
    """Field of the cells ``>= threshold`` (not unknown) within ``radius`` m of the robot (a square window),
    ignoring cells further than ``behind_dist`` behind the robot."""
    res = costmap.resolution
    ny, nx = costmap.shape
    ij = costmap.world_to_cell(np.array([robot_xy]))[0]
    r = int(np.ceil(radius / res))
    ilo, ihi = max(0, ij[0] - r), min(ny, ij[0] + r + 1)
    jlo, jhi = max(0, ij[1] - r), min(nx, ij[1] + r + 1)
    origin = (costmap.origin[0] + jlo * res, costmap.origin[1] + ilo * res)
    if ilo >= ihi - 1 or jlo >= jhi - 1:
        return ObstacleField(
            np.full((2, 2), _FAR), origin, res, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0)
        )
    sub = costmap.data[ilo:ihi, jlo:jhi]
    mask = (sub >= threshold) & (sub != 255)
    yy = origin[1] + (np.arange(ihi - ilo) + 0.5) * res
    xx = origin[0] + (np.arange(jhi - jlo) + 0.5) * res
    along = (xx[None, :] - robot_xy[0]) * np.cos(robot_yaw) + (yy[:, None] - robot_xy[1]) * np.sin(robot_yaw)
    mask &= along >= -behind_dist
    if not mask.any():
        sdf = np.full(mask.shape, _FAR)
        return ObstacleField(sdf, origin, res, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))
    out = exact_distance_cells(~mask) * res - 0.5 * res
    inn = exact_distance_cells(mask) * res - 0.5 * res
    sdf = np.where(mask, -inn, out)
    labels, m = ndimage.label(mask, structure=np.ones((3, 3)))
    ii, jj = np.nonzero(labels)
    lab = labels[ii, jj] - 1
    cx = origin[0] + (jj + 0.5) * res
    cy = origin[1] + (ii + 0.5) * res
    cnt = np.bincount(lab, minlength=m).astype(float)
    centroids = np.stack([np.bincount(lab, cx, m) / cnt, np.bincount(lab, cy, m) / cnt], axis=1)
    d2 = (cx - centroids[lab, 0]) ** 2 + (cy - centroids[lab, 1]) ** 2
    radii = np.sqrt(np.maximum(ndimage.maximum(d2, lab, np.arange(m)), 0.0)) + 0.5 * res
    # Representative: the cluster's cell closest to its centroid (inside the obstacle, even for an L-shape).
    order = np.lexsort((d2, lab))
    first = order[np.searchsorted(lab[order], np.arange(m))]
    reps = np.stack([cx[first], cy[first]], axis=1)
    return ObstacleField(sdf, origin, res, reps, centroids, np.asarray(radii, dtype=float).reshape(m))
