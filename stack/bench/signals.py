"""What an episode records beyond its outcome, so a failure can be explained in terms a user can act on
(:mod:`stack.bench.diagnosis`): how lethal the map was under and around the robot, how long the global
planner had no path, why the local planner's cycles failed, how many manoeuvres ran and how long the robot
stood still."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from stack.core.messages import LETHAL, UNKNOWN, Costmap
from stack.runtime.observer import RunnerObserver

#: m beyond the circumscribed disc that counts as "around the robot".
SURROUND_M = 1.0


def footprint_lethal_fraction(
    costmap: Costmap, pose: tuple[float, float, float], samples: np.ndarray
) -> float:
    """Fraction of the footprint ``samples`` (K, 2) at ``pose`` (x, y, yaw) that lie in lethal cells (cells
    outside the map count as not lethal)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    xy = np.stack(
        [pose[0] + c * samples[:, 0] - s * samples[:, 1], pose[1] + s * samples[:, 0] + c * samples[:, 1]], 1
    )
    ij = costmap.world_to_cell(xy)
    ok = costmap.in_bounds(ij)
    vals = np.zeros(len(ij), dtype=np.uint8)
    vals[ok] = costmap.data[ij[ok, 0], ij[ok, 1]]
    return float(np.mean((vals >= LETHAL) & (vals != UNKNOWN)))


def lethal_fraction(
    costmap: Costmap, centre: tuple[float, float] | None = None, radius: float = 0.0
) -> float:
    """Fraction of the known cells that are lethal: of the whole map, or of the cells whose centre lies
    within ``radius`` m of ``centre``; 0 when no such cell is known."""
    data = costmap.data
    known = data != UNKNOWN
    if centre is not None:
        ny, nx = data.shape
        ox, oy = costmap.origin
        xs = ox + (np.arange(nx) + 0.5) * costmap.resolution
        ys = oy + (np.arange(ny) + 0.5) * costmap.resolution
        near = (xs[None, :] - centre[0]) ** 2 + (ys[:, None] - centre[1]) ** 2 <= radius**2
        known = known & near
    n = int(np.count_nonzero(known))
    return float(np.count_nonzero(known & (data >= LETHAL)) / n) if n else 0.0


def stationary_times(trajectory: np.ndarray, stop_speed: float) -> tuple[float, float]:
    """(total seconds, seconds at the end) the robot's centre moved slower than ``stop_speed`` m/s, from the
    recorded trajectory (N, >= 3) [t, x, y, ...]; a rotation in place counts as stationary."""
    traj = np.asarray(trajectory, dtype=float)
    if traj.ndim != 2 or len(traj) < 2:
        return 0.0, 0.0
    dt = np.diff(traj[:, 0])
    still = np.hypot(*np.diff(traj[:, 1:3], axis=0).T) < stop_speed * np.maximum(dt, 1e-9)
    total = float(np.sum(dt[still]))
    moving = np.flatnonzero(~still)
    tail = float(np.sum(dt[moving[-1] + 1 :])) if len(moving) else total
    return round(total, 3), round(tail, 3)


@dataclass
class EpisodeSignals(RunnerObserver):
    """A runner observer collecting the episode's signals from the bus: the first local map's lethal
    fractions under the footprint and around it, the median lethal fraction of the local map and the worst
    one under the footprint over the run, the seconds the global plan said "no path", the local planner's
    failed cycles by reason and the manoeuvres started. ``bus``: the runner's bus (for the true pose);
    ``samples``: the footprint's samples; ``circumscribed_radius``: m."""

    bus: Any
    samples: np.ndarray
    circumscribed_radius: float
    start_footprint_lethal: float | None = None
    start_surround_lethal: float | None = None
    footprint_lethal_max: float = 0.0
    local_lethal: list[float] = field(default_factory=list)
    local_failures: Counter = field(default_factory=Counter)
    manoeuvres: int = 0
    no_path_s: float = 0.0
    _no_path_since: float | None = None
    _in_manoeuvre: bool = False

    def on_publish(self, topic: str, value: Any, t: float) -> None:
        if topic == "map":
            self._on_map(value.local)
        elif topic == "global_plan":
            if value.status == "no_path" and self._no_path_since is None:
                self._no_path_since = t
            elif value.status != "no_path" and self._no_path_since is not None:
                self.no_path_s += t - self._no_path_since
                self._no_path_since = None
        elif topic == "local_plan":
            plan = value.plan
            if plan.status in ("failed", "recovering", "aborted") and plan.reason:
                self.local_failures[plan.reason] += 1
            manoeuvre = plan.cmd.reason.startswith("manoeuvre_")
            self.manoeuvres += int(manoeuvre and not self._in_manoeuvre)
            self._in_manoeuvre = manoeuvre

    def _on_map(self, local: Costmap) -> None:
        state = self.bus.latest("truth_state")
        if state is None:
            return
        pose = (state.pose.x, state.pose.y, state.pose.yaw)
        under = footprint_lethal_fraction(local, pose, self.samples)
        if self.start_footprint_lethal is None:
            self.start_footprint_lethal = round(under, 4)
            radius = self.circumscribed_radius + SURROUND_M
            self.start_surround_lethal = round(lethal_fraction(local, pose[:2], radius), 4)
        self.footprint_lethal_max = max(self.footprint_lethal_max, round(under, 4))
        self.local_lethal.append(lethal_fraction(local))

    def record(self, t_end: float) -> dict[str, Any]:
        """The signals as :class:`~stack.bench.results.EpisodeResult` fields, the run ending at ``t_end``."""
        no_path = self.no_path_s + (t_end - self._no_path_since if self._no_path_since is not None else 0.0)
        median = round(float(np.median(self.local_lethal)), 4) if self.local_lethal else None
        return {
            "start_footprint_lethal": self.start_footprint_lethal,
            "start_surround_lethal": self.start_surround_lethal,
            "footprint_lethal_max": round(self.footprint_lethal_max, 4) if self.local_lethal else None,
            "local_lethal_median": median,
            "no_path_s": round(no_path, 3),
            "local_failures": dict(sorted(self.local_failures.items())),
            "manoeuvres": self.manoeuvres,
        }
