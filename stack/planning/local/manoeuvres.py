"""Manoeuvres for a skid-steer robot in tight spots: rotation in place and short reversing.

A forward-driving planner cannot get a 1.9 m footprint out of a spot where it faces away from its path and
the turn forward is blocked (a gate mouth, a dead end). :func:`choose_manoeuvre` picks what the costmap
allows: a rotation in place to face the path when the footprint swept by the turn is free (the
circumscribed disc free, or every footprint along the turn), else reversing along a straight or curved arc
whose footprint is free, as short as makes that rotation possible (or, when none does, the arc that leaves
the smallest heading error). :class:`ManoeuvreRunner` drives the chosen manoeuvre cycle by cycle, checking
the footprint just ahead of the motion on each new costmap, and says when the planner may take over.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from stack.core.messages import LETHAL, Costmap
from stack.core.transforms import wrap_angle
from stack.planning.costmaps import footprint_collides
from stack.planning.local.config import ManoeuvreConfig

#: Angular step (rad) between the footprints checked along a rotation.
SWEEP_STEP_RAD = 0.1
#: Step (m) between the footprints checked along a reversing arc.
ARC_STEP_M = 0.1
#: Shortest reversing (m) worth driving when it does not make the rotation possible.
MIN_REVERSE_M = 0.3
#: Heading error (rad) under which a rotation is done.
ROTATE_DONE_RAD = 0.1
#: Each cycle the footprint this far ahead of the motion (rad of turn, m of reversing) must be free.
LOOKAHEAD_RAD, LOOKAHEAD_M = 0.2, 0.3

ManoeuvreKind = Literal["rotate", "reverse"]


@dataclass(frozen=True)
class Manoeuvre:
    """A manoeuvre from ``start`` (x, y, yaw): reversing ``distance`` m along an arc of ``curvature`` 1/m
    (see :func:`reverse_arc` for its sign), then, if ``then_rotate``,
    a rotation in place to ``yaw``; ``kind`` is the first motion (``distance`` 0 for a pure rotation)."""

    kind: ManoeuvreKind
    start: tuple[float, float, float]
    yaw: float
    distance: float = 0.0
    curvature: float = 0.0
    then_rotate: bool = True


def disc_free(costmap: Costmap, xy: np.ndarray, radius: float) -> bool:
    """Whether no lethal cell (unknown excluded) lies within ``radius`` m of ``xy`` (cells outside the map
    count as free, as in :func:`footprint_collides`)."""
    n = int(math.ceil(radius / costmap.resolution)) + 1
    i0, j0 = costmap.world_to_cell(np.asarray(xy, dtype=float)[None, :])[0]
    ii, jj = np.mgrid[i0 - n : i0 + n + 1, j0 - n : j0 + n + 1]
    ij = np.stack([ii.ravel(), jj.ravel()], axis=1)
    ij = ij[costmap.in_bounds(ij)]
    if not len(ij):
        return True
    ox, oy = costmap.origin
    res = costmap.resolution
    # nearest point of each cell to the centre, so a cell the disc only grazes counts
    cx = np.clip(xy[0], ox + ij[:, 1] * res, ox + (ij[:, 1] + 1) * res)
    cy = np.clip(xy[1], oy + ij[:, 0] * res, oy + (ij[:, 0] + 1) * res)
    near = np.hypot(cx - xy[0], cy - xy[1]) <= radius
    vals = costmap.data[ij[near, 0], ij[near, 1]]
    return not bool(((vals >= LETHAL) & (vals != 255)).any())


def rotation_poses(pose: np.ndarray, yaw: float) -> np.ndarray:
    """(K, 3) poses turning ``pose`` in place to ``yaw`` the short way, every :data:`SWEEP_STEP_RAD` at most,
    the start excluded and ``yaw`` included (empty when it already faces ``yaw``)."""
    err = wrap_angle(yaw - pose[2])
    k = int(math.ceil(abs(err) / SWEEP_STEP_RAD))
    if k == 0:
        return np.zeros((0, 3))
    f = np.arange(1, k + 1) / k
    return np.column_stack([np.full(k, pose[0]), np.full(k, pose[1]), pose[2] + f * err])


def rotation_clear(
    costmap: Costmap, pose: np.ndarray, yaw: float, samples: np.ndarray, circumscribed_radius: float
) -> bool:
    """Whether the robot at ``pose`` (x, y, yaw) can turn in place to ``yaw``: its circumscribed disc is
    free, or else the footprint ``samples`` (K, 2) at every step of the turn is."""
    if disc_free(costmap, pose[:2], circumscribed_radius):
        return True
    poses = rotation_poses(pose, yaw)
    return not len(poses) or not bool(footprint_collides(costmap, poses, samples).any())


def reverse_arc(pose: np.ndarray, distance: float, curvature: float, step: float = ARC_STEP_M) -> np.ndarray:
    """(K, 3) poses reversing from ``pose`` along an arc, every ``step`` m out to ``distance`` m (the start
    excluded): the motion of v < 0, omega = curvature * v, so a positive curvature turns the heading
    clockwise (the rear swings to the right)."""
    k = max(1, int(math.ceil(distance / step)))
    s = -np.arange(1, k + 1) * (distance / k)  # signed arc length, negative backwards
    yaw = pose[2] + curvature * s
    if abs(curvature) < 1e-9:
        x = pose[0] + s * math.cos(pose[2])
        y = pose[1] + s * math.sin(pose[2])
    else:
        x = pose[0] + (np.sin(yaw) - math.sin(pose[2])) / curvature
        y = pose[1] - (np.cos(yaw) - math.cos(pose[2])) / curvature
    return np.column_stack([x, y, yaw])


def _free_prefix(costmap: Costmap, poses: np.ndarray, samples: np.ndarray) -> int:
    """How many of ``poses`` (in order) the footprint passes before the first one touching a lethal cell."""
    hit = footprint_collides(costmap, poses, samples)
    return int(np.argmax(hit)) if hit.any() else len(poses)


def choose_manoeuvre(
    pose: np.ndarray,
    target_xy: np.ndarray,
    costmap: Costmap,
    samples: np.ndarray,
    *,
    circumscribed_radius: float,
    cfg: ManoeuvreConfig,
) -> Manoeuvre | None:
    """The manoeuvre that turns the robot at ``pose`` (x, y, yaw) towards ``target_xy`` (a point on its
    path): a rotation in place when it is clear; else the shortest reversing (straight, or arcs of
    ``cfg.reverse_curvature`` to either side, up to ``cfg.reverse_dist``) after which it is, followed by the
    rotation; else the reversing of at least :data:`MIN_REVERSE_M` that leaves the smallest heading error;
    None when the footprint can do none of these."""
    pose = np.asarray(pose, dtype=float)
    start = (float(pose[0]), float(pose[1]), float(pose[2]))

    def facing(p: np.ndarray) -> float:
        return math.atan2(target_xy[1] - p[1], target_xy[0] - p[0])

    yaw = facing(pose)
    turn = abs(wrap_angle(yaw - pose[2])) > ROTATE_DONE_RAD
    if turn and rotation_clear(costmap, pose, yaw, samples, circumscribed_radius):
        return Manoeuvre("rotate", start, yaw)
    best: tuple[float, Manoeuvre] | None = None  # (reversing distance, manoeuvre) that makes the turn
    fallback: tuple[float, Manoeuvre] | None = None  # (heading error left, manoeuvre)
    k = cfg.reverse_curvature
    for curvature in dict.fromkeys((0.0, k, -k)):
        arc = reverse_arc(pose, cfg.reverse_dist, curvature)
        n = _free_prefix(costmap, arc, samples)
        step = cfg.reverse_dist / len(arc)
        for m in range(n):
            dist = (m + 1) * step
            if best is not None and dist >= best[0]:
                break
            p = arc[m]
            if rotation_clear(costmap, p, facing(p), samples, circumscribed_radius):
                best = (dist, Manoeuvre("reverse", start, facing(p), dist, curvature, True))
                break
        if n and n * step >= MIN_REVERSE_M:
            p = arc[n - 1]
            err = abs(wrap_angle(facing(p) - p[2]))
            if fallback is None or err < fallback[0] - 1e-9:
                fallback = (err, Manoeuvre("reverse", start, facing(p), n * step, curvature, False))
    if best is not None:
        return best[1]
    return fallback[1] if fallback is not None else None


class ManoeuvreRunner:
    """Drives one :class:`Manoeuvre`: reversing at ``cfg.reverse_vel`` along its arc, then rotating at
    ``cfg.rotate_vel`` to its yaw; each cycle the footprint :data:`LOOKAHEAD_M` behind / :data:`LOOKAHEAD_RAD`
    into the turn is checked on the newest costmap and a blocked motion ends early. At most
    ``cfg.max_cycles`` cycles."""

    def __init__(
        self, manoeuvre: Manoeuvre, cfg: ManoeuvreConfig, samples: np.ndarray, circumscribed_radius: float
    ) -> None:
        self.manoeuvre = manoeuvre
        self.cfg = cfg
        self.samples = samples
        self.circumscribed_radius = circumscribed_radius
        self.phase: ManoeuvreKind | Literal["done"] = manoeuvre.kind
        self.cycles = 0

    def command(self, pose: np.ndarray, costmap: Costmap) -> tuple[float, float]:
        """(v, omega) for this cycle at ``pose`` (x, y, yaw); (0, 0) once :attr:`phase` is ``done``."""
        self.cycles += 1
        if self.cycles > self.cfg.max_cycles:
            self.phase = "done"
        m = self.manoeuvre
        if self.phase == "reverse":
            gone = math.hypot(pose[0] - m.start[0], pose[1] - m.start[1])
            ahead = reverse_arc(pose, min(LOOKAHEAD_M, max(m.distance - gone, ARC_STEP_M)), m.curvature)
            if gone >= m.distance - 1e-3 or footprint_collides(costmap, ahead, self.samples).any():
                self.phase = "rotate" if m.then_rotate else "done"
            else:
                v = -self.cfg.reverse_vel
                return v, m.curvature * v
        if self.phase == "rotate":
            err = wrap_angle(m.yaw - pose[2])
            if abs(err) <= ROTATE_DONE_RAD:
                self.phase = "done"
                return 0.0, 0.0
            nxt = float(pose[2]) + math.copysign(min(LOOKAHEAD_RAD, abs(err)), err)
            if not rotation_clear(costmap, pose, nxt, self.samples, self.circumscribed_radius):
                self.phase = "done"
                return 0.0, 0.0
            return 0.0, math.copysign(self.cfg.rotate_vel, err)
        return 0.0, 0.0
