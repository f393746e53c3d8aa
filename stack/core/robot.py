"""The robot, described once: footprint polygon, heights, wheel geometry and the platform's limits.

Every consumer derives what it needs from :class:`RobotModel` (the costmap's inscribed radius, the planners'
footprint, the LiDAR self-filter box, the simulator's body and wheels, the benchmark's clearance), as Nav2
declares ``footprint`` once and its inflation layer derives the inscribed radius from it. The default is the
1.9 x 1.2 m skid-steer UGV the stack was built for. Frames: base_link, x forward, y left, z up, at the centre
of the footprint ``base_height`` above the ground.

The model stands alone (``RobotModel.model_validate(yaml.safe_load(...))``) and is ``StackConfig.robot``.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

#: Largest |coordinate| (m) a footprint vertex may have.
MAX_EXTENT = 10.0

#: The default footprint: 1.9 m along x by 1.2 m along y, centred on base_link (counter-clockwise).
DEFAULT_FOOTPRINT: tuple[tuple[float, float], ...] = ((0.95, 0.6), (-0.95, 0.6), (-0.95, -0.6), (0.95, -0.6))


def _segment_distance(px: float, py: float, a: tuple[float, float], b: tuple[float, float]) -> float:
    """Distance from (px, py) to the segment a-b (Nav2's ``distanceToLine``: clamped projection)."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    sq = dx * dx + dy * dy
    t = 0.0 if sq == 0.0 else min(1.0, max(0.0, ((px - a[0]) * dx + (py - a[1]) * dy) / sq))
    return math.hypot(px - (a[0] + t * dx), py - (a[1] + t * dy))


def _cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _segments_cross(p1, p2, q1, q2) -> bool:
    """Whether the closed segments p1-p2 and q1-q2 share a point."""
    d1, d2 = _cross(q1, q2, p1), _cross(q1, q2, p2)
    d3, d4 = _cross(p1, p2, q1), _cross(p1, p2, q2)
    if ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0)) and 0 not in (d1, d2, d3, d4):
        return True

    def on(a, b, c, d) -> bool:  # c collinear with a-b and inside its bounding box
        return (
            d == 0
            and min(a[0], b[0]) <= c[0] <= max(a[0], b[0])
            and min(a[1], b[1]) <= c[1] <= max(a[1], b[1])
        )

    return on(q1, q2, p1, d1) or on(q1, q2, p2, d2) or on(p1, p2, q1, d3) or on(p1, p2, q2, d4)


def points_in_polygon(points: np.ndarray, polygon: np.ndarray, *, tol: float = 1e-9) -> np.ndarray:
    """(N,) bool: whether each point (N, 2) lies inside ``polygon`` (K, 2) or within ``tol`` of its edges."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    poly = np.asarray(polygon, dtype=float)
    x, y = pts[:, 0:1], pts[:, 1:2]
    ax, ay = poly[:, 0], poly[:, 1]
    bx, by = np.roll(ax, -1), np.roll(ay, -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        crosses = ((ay > y) != (by > y)) & (x < (bx - ax) * (y - ay) / (by - ay) + ax)
    inside = crosses.sum(axis=1) % 2 == 1
    dx, dy = bx - ax, by - ay
    sq = np.maximum(dx * dx + dy * dy, 1e-300)
    t = np.clip(((x - ax) * dx + (y - ay) * dy) / sq, 0.0, 1.0)
    near = (np.hypot(x - (ax + t * dx), y - (ay + t * dy)) <= tol).any(axis=1)
    return inside | near


class RobotModel(BaseModel):
    """One robot: geometry (base_link frame, metres) and the platform's velocity / acceleration limits."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    footprint: tuple[tuple[float, float], ...] = Field(
        DEFAULT_FOOTPRINT,
        min_length=3,
        max_length=64,
        description="footprint polygon vertices (x, y) in base_link (m), in order around the outline: a "
        "simple polygon containing base_link (Nav2 footprint)",
    )
    base_height: float = Field(0.46, gt=0.0, le=3.0, description="base_link height above the ground (m)")
    body_height: float = Field(
        1.2,
        gt=0.0,
        le=5.0,
        description="top of the body above the ground, sensors included (m): obstacles entirely above it "
        "pass over the robot",
    )
    wheel_base: float = Field(
        1.05, gt=0.0, le=2 * MAX_EXTENT, description="distance between the front and rear wheel contacts (m)"
    )
    track_width: float = Field(
        0.725, gt=0.0, le=2 * MAX_EXTENT, description="distance between the left and right wheel contacts (m)"
    )
    max_vel_forward: float = Field(5.0, gt=0.0, le=20.0, description="platform forward speed limit (m/s)")
    max_vel_backward: float = Field(0.5, ge=0.0, le=20.0, description="platform reverse speed limit (m/s)")
    max_yaw_rate: float = Field(2.0, gt=0.0, le=10.0, description="platform yaw-rate limit (rad/s)")
    max_acc_linear: float = Field(
        4.0, gt=0.0, le=50.0, description="platform linear acceleration limit (m/s^2)"
    )
    max_acc_angular: float = Field(
        2.0, gt=0.0, le=50.0, description="platform angular acceleration limit (rad/s^2)"
    )
    max_slope_deg: float = Field(30.0, gt=0.0, le=90.0, description="steepest terrain the robot climbs (deg)")

    @field_validator("footprint")
    @classmethod
    def _simple_polygon_around_origin(
        cls, v: tuple[tuple[float, float], ...]
    ) -> tuple[tuple[float, float], ...]:
        if any(not (math.isfinite(c) and abs(c) <= MAX_EXTENT) for p in v for c in p):
            raise ValueError(f"footprint vertices must be finite and within +-{MAX_EXTENT} m")
        n = len(v)
        for i in range(n):
            if v[i] == v[(i + 1) % n]:
                raise ValueError(f"footprint vertex {i} repeats the next one")
        for i in range(n):
            for j in range(i + 1, n):
                if j == i + 1 or (i == 0 and j == n - 1):
                    continue  # adjacent edges share a vertex
                if _segments_cross(v[i], v[(i + 1) % n], v[j], v[(j + 1) % n]):
                    raise ValueError(f"footprint is not a simple polygon: edges {i} and {j} cross")
        area2 = sum(v[i][0] * v[(i + 1) % n][1] - v[(i + 1) % n][0] * v[i][1] for i in range(n))
        if area2 == 0.0:
            raise ValueError("footprint has zero area")
        poly = np.asarray(v, dtype=float)
        if (
            not points_in_polygon(np.zeros((1, 2)), poly, tol=0.0)[0]
            or min(_segment_distance(0.0, 0.0, v[i], v[(i + 1) % n]) for i in range(n)) <= 0.0
        ):
            raise ValueError("footprint must contain base_link (0, 0) strictly inside")
        return v

    @model_validator(mode="after")
    def _wheels_inside(self) -> RobotModel:
        hx, hy = 0.5 * self.wheel_base, 0.5 * self.track_width
        wheels = np.array([[hx, hy], [hx, -hy], [-hx, hy], [-hx, -hy]])
        if not points_in_polygon(wheels, self.polygon).all():
            raise ValueError("wheel contacts (wheel_base x track_width) must lie within the footprint")
        if self.body_height <= self.base_height:
            raise ValueError("body_height must be above base_height")
        return self

    # ------------------------------------------------------------------ derived geometry
    @property
    def polygon(self) -> np.ndarray:
        """The footprint (K, 2) float64 in base_link (a fresh array)."""
        return np.asarray(self.footprint, dtype=float)

    @property
    def x_range(self) -> tuple[float, float]:
        """(min, max) x of the footprint (m)."""
        xs = [p[0] for p in self.footprint]
        return min(xs), max(xs)

    @property
    def y_range(self) -> tuple[float, float]:
        """(min, max) y of the footprint (m)."""
        ys = [p[1] for p in self.footprint]
        return min(ys), max(ys)

    @property
    def length(self) -> float:
        """Extent of the footprint along x (m)."""
        lo, hi = self.x_range
        return hi - lo

    @property
    def width(self) -> float:
        """Extent of the footprint along y (m)."""
        lo, hi = self.y_range
        return hi - lo

    @property
    def half_length(self) -> float:
        """Largest |x| of the footprint (m): half the length for a footprint centred on base_link."""
        return max(abs(p[0]) for p in self.footprint)

    @property
    def half_width(self) -> float:
        """Largest |y| of the footprint (m): half the width for a footprint centred on base_link."""
        return max(abs(p[1]) for p in self.footprint)

    @property
    def inscribed_radius(self) -> float:
        """Distance (m) from base_link to the nearest footprint edge (as Nav2's
        ``calculateMinAndMaxDistances``)."""
        v, n = self.footprint, len(self.footprint)
        return min(_segment_distance(0.0, 0.0, v[i], v[(i + 1) % n]) for i in range(n))

    @property
    def circumscribed_radius(self) -> float:
        """Distance (m) from base_link to the farthest footprint vertex."""
        return max(math.hypot(x, y) for x, y in self.footprint)

    @property
    def is_centred_rectangle(self) -> bool:
        """Whether the footprint is the axis-aligned rectangle +-half_length x +-half_width."""
        hx, hy = self.half_length, self.half_width
        corners = {(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)}
        return len(self.footprint) == 4 and set(self.footprint) == corners

    @property
    def wheel_offsets(self) -> np.ndarray:
        """Wheel contact offsets (4, 2) in base_link: front-left, front-right, rear-left, rear-right."""
        wx, wy = 0.5 * self.wheel_base, 0.5 * self.track_width
        return np.array([[wx, wy], [wx, -wy], [-wx, wy], [-wx, -wy]])

    def footprint_samples(self, spacing: float = 0.1) -> np.ndarray:
        """(K, 2) points filling the footprint (base_link), boundary included, at most ``spacing`` apart: the
        points a footprint collision check tests against a costmap."""
        if spacing <= 0.0:
            raise ValueError("spacing must be positive")
        (x0, x1), (y0, y1) = self.x_range, self.y_range
        nx = max(2, int(np.ceil((x1 - x0) / spacing)) + 1)
        ny = max(2, int(np.ceil((y1 - y0) / spacing)) + 1)
        gx, gy = np.meshgrid(np.linspace(x0, x1, nx), np.linspace(y0, y1, ny))
        grid = np.stack([gx.ravel(), gy.ravel()], axis=1)
        if self.is_centred_rectangle:
            return grid
        poly = self.polygon
        edges = []
        for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
            k = max(1, int(np.ceil(np.hypot(*(b - a)) / spacing)))
            edges.append(a + (b - a) * (np.arange(k)[:, None] / k))
        return np.vstack([grid[points_in_polygon(grid, poly)], *edges])

    def footprint_at(self, x: float, y: float, yaw: float) -> np.ndarray:
        """The footprint polygon (K, 2) placed at the planar pose (x, y, yaw) (odom metres)."""
        c, s = math.cos(yaw), math.sin(yaw)
        p = self.polygon
        return np.stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]], axis=1)
