"""Crown contacts: the robot's footprint entering the volume of a tree crown low enough to touch its body.

Crowns are not colliders in the simulator (nor in the paper's stage), so driving under a low crown leaves
the collision count at zero although a real robot would push into the branches. A crown counts when its
lowest branch is below the robot's body height (``RobotModel.body_height``) above the ground at the trunk;
its volume below the body's top is the cone's widest part, so the footprint enters it when the footprint
polygon meets the crown's base disc (``crown_radius`` around the trunk).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from stack.core.robot import RobotModel
from stack.runtime.observer import RunnerObserver
from stack.worlds import TreeObstacle, World


@dataclass(frozen=True)
class LowCrowns:
    """The low crowns of a world: ``ids`` (C,), trunk centres ``xy`` (C, 2) and base radii ``radius`` (C,)."""

    ids: tuple[str, ...]
    xy: np.ndarray
    radius: np.ndarray

    @classmethod
    def of(cls, world: World, body_height: float) -> LowCrowns:
        """The crowns of ``world`` whose lowest branch is below ``body_height`` (m above their ground)."""
        trees = [
            o
            for o in world.spec.obstacles
            if isinstance(o, TreeObstacle) and o.lowest_branch_z - o.ground_z < body_height
        ]
        return cls(
            ids=tuple(t.id for t in trees),
            xy=np.array([(t.x, t.y) for t in trees], dtype=float).reshape(-1, 2),
            radius=np.array([t.crown_radius for t in trees], dtype=float),
        )


def polygon_disc_distance(polygon: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Distance (C,) from each of ``centres`` (C, 2) to the convex-or-not simple ``polygon`` (K, 2): 0 inside,
    else the distance to its nearest edge."""
    p = np.asarray(polygon, dtype=float)
    c = np.asarray(centres, dtype=float).reshape(-1, 2)
    a, b = p, np.roll(p, -1, axis=0)
    ab = b - a  # (K, 2)
    ac = c[:, None, :] - a[None, :, :]  # (C, K, 2)
    t = np.clip(np.sum(ac * ab, axis=2) / np.maximum(np.sum(ab * ab, axis=1), 1e-12), 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    dist = np.min(np.hypot(*(c[:, None, :] - nearest).transpose(2, 0, 1)), axis=1)
    # even-odd rule: a horizontal ray from each centre crosses the edges an odd number of times inside
    ay, by = a[:, 1][None], b[:, 1][None]
    cy, cx = c[:, 1:2], c[:, 0:1]
    straddle = (ay > cy) != (by > cy)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = a[:, 0][None] + (cy - ay) * (b[:, 0] - a[:, 0])[None] / (by - ay)
    inside = np.sum(straddle & (cx < x_cross), axis=1) % 2 == 1
    return np.where(inside, 0.0, dist)


@dataclass
class CrownContacts(RunnerObserver):
    """A runner observer counting crown contacts on the true pose (``truth_state``): each time the footprint
    starts overlapping a low crown's base disc counts one contact (staying under it counts once);
    ``seconds`` totals the time spent in contact with any low crown."""

    crowns: LowCrowns
    robot: RobotModel
    contacts: int = 0
    seconds: float = 0.0
    per_crown: dict[str, int] = field(default_factory=dict)
    _inside: np.ndarray | None = None
    _last_t: float | None = None

    def on_publish(self, topic: str, value: Any, t: float) -> None:
        if topic != "truth_state" or len(self.crowns.ids) == 0:
            return
        pose = value.pose
        reach = self.crowns.radius + self.robot.circumscribed_radius
        near = np.hypot(self.crowns.xy[:, 0] - pose.x, self.crowns.xy[:, 1] - pose.y) <= reach
        inside = np.zeros(len(self.crowns.ids), dtype=bool)
        if near.any():
            polygon = self.robot.footprint_at(pose.x, pose.y, pose.yaw)
            idx = np.flatnonzero(near)
            inside[idx] = polygon_disc_distance(polygon, self.crowns.xy[idx]) < self.crowns.radius[idx]
        before = self._inside if self._inside is not None else np.zeros_like(inside)
        for k in np.flatnonzero(inside & ~before):
            self.contacts += 1
            cid = self.crowns.ids[k]
            self.per_crown[cid] = self.per_crown.get(cid, 0) + 1
        if self._last_t is not None and before.any():
            self.seconds += max(0.0, t - self._last_t)
        self._inside, self._last_t = inside, t

    def record(self) -> dict[str, Any]:
        """The counts as :class:`~stack.bench.results.EpisodeResult` fields."""
        return {"crown_contacts": self.contacts, "crown_contact_s": round(self.seconds, 3)}
