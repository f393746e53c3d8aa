"""Cost-aware 8-connected grid A* on the inflated global costmap (Nav2 value convention).

Moving into a cell costs ``step_length * (neutral_cost + cost_factor * cell_cost)`` (in cells), as Nav2's
planners do; inscribed (253) and lethal (254) cells are impassable, unknown (255) cells cost
``unknown_cost`` when ``allow_unknown``. Diagonal moves never cut the corner of an impassable cell.

The search (:func:`astar_grid`) is exact A* run in compiled code: scipy's Dijkstra on A*'s reduced edge
costs inside an octile ellipse around start and goal (:mod:`stack.planning.grid_search`), so the returned
cost is the optimum of the full grid.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from stack.core.distance import exact_distance_cells
from stack.core.geometry import polyline_length
from stack.core.messages import INSCRIBED, LETHAL, UNKNOWN, Costmap
from stack.planning.grid_search import reduced_cost_astar
from stack.planning.hysteresis import path_cost, path_passable, path_valid, prefer_current, prune_path
from stack.planning.path_smoothing import smooth_path

log = logging.getLogger(__name__)



class AStarConfig(BaseModel):
    """Global planner settings (``planning.astar`` in the presets)."""

    model_config = ConfigDict(extra="forbid")

    neutral_cost: float = Field(
        50.0, ge=1.0, le=252.0, description="cost of one free cell step (Nav2 NavFn: 50)"
    )
    cost_factor: float = Field(
        0.8, ge=0.0, le=10.0, description="weight of the cell's costmap value added to the neutral cost"
    )
    allow_unknown: bool = Field(
        True, description="plan through unknown (255) cells (the paper: unknown allowed)"
    )
    unknown_cost: float = Field(
        50.0, ge=0.0, le=252.0, description="costmap value used for unknown cells when allow_unknown"
    )
    goal_snap_radius: float = Field(
        1.0,
        ge=0.0,
        le=10.0,
        description="m; an impassable goal is moved to the nearest free cell within this",
    )
    start_escape_radius: float = Field(
        1.5,
        ge=0.0,
        le=5.0,
        description="m; inscribed (not lethal) cells this close to the start are passable",
    )
    smooth: bool = Field(True, description="shortcut the cell path where the straight line stays as safe")
    path_resolution: float = Field(
        0.15, gt=0.0, le=2.0, description="m; spacing of the returned (smoothed, resampled) path points"
    )
    search_margin: float = Field(
        3.0,
        ge=0.0,
        le=100.0,
        description="m; detour the first search ellipse admits (it grows x4 until it holds a path)",
    )
    replan_rate_hz: float = Field(2.0, ge=1.0, le=5.0, description="periodic replanning rate (paper: 1-5 Hz)")
    min_clearance: float = Field(
        0.0,
        ge=0.0,
        le=5.0,
        description="m; planning safety margin (not in the paper): first plan only through cells this far "
        "or more from a lethal cell, so the path avoids passages narrower than the local planner's clearance "
        "(a fallback plans on the plain inflated costmap when no such path exists). 0: off (the paper)",
    )
    camera_trust_range: float = Field(
        0.0,
        ge=0.0,
        le=100.0,
        description="m; optimistic fallback for camera maps (not in the paper): when A* finds no path, it "
        "plans again with every lethal cell whose latest camera observation was farther than this from the "
        "camera (and the inscribed cells only such cells make impassable) passable at doubtful_cost. "
        "Monocular depth error grows with range, so a wall of such cells at the edge of the mapped region "
        "may be a depth error; driving towards it re-observes it from closer, which either confirms it "
        "(the next plan avoids it) or clears it. LiDAR cells are never doubtful. 0: off (the paper: no path "
        "is a recovery)",
    )
    doubtful_cost: int = Field(
        252,
        ge=1,
        le=252,
        description="costmap value given to doubtful cells by the camera_trust_range fallback",
    )
    max_expansions: int = Field(
        2_000_000, ge=1000, le=50_000_000, description="safety cap on expanded cells before giving up"
    )
    switch_margin: float = Field(
        0.0,
        ge=0.0,
        le=0.9,
        description="route hysteresis (not in the paper; Nav2 / move_base practice): a replan keeps the "
        "current path while it stays valid (no inscribed / lethal cell ahead on the newest costmap, the "
        "robot within keep_max_deviation of it, min_clearance along it whenever the fresh plan has it) "
        "unless the fresh plan costs this fraction less than the current path's remaining cost (0.15: "
        "15 % cheaper). A new goal, a blocked path or a recovery always take the fresh plan. 0: off (the "
        "paper: every replan replaces the path)",
    )
    keep_max_deviation: float = Field(
        1.5,
        ge=0.0,
        le=10.0,
        description="m; route hysteresis keeps the current path only while the robot is this close to it",
    )


@dataclass(frozen=True)
class GlobalPlan:
    """A global path in the costmap's frame.

    ``path``: (N, 2) metres, start first; ``cells``: (K, 2) (i, j) raw A* cells; ``cost``: accumulated step
    cost (neutral-cost units times metres); ``reaches_goal``: whether the path ends within the goal
    tolerance of the requested goal (False when the goal lay outside the map and the path ends at the border);
    ``kept``: the route hysteresis kept the previous path (pruned at the robot) instead of the fresh plan.
    """

    t: float
    frame: str
    path: np.ndarray
    cells: np.ndarray
    cost: float
    length: float
    expanded: int
    goal: tuple[float, float]
    reaches_goal: bool
    kept: bool = False


def step_costs(costmap: Costmap, config: AStarConfig) -> np.ndarray:
    """(ny, nx) float cost of entering each cell per unit step; ``inf`` where impassable."""
    data = costmap.data
    c = data.astype(np.float64)
    unknown = data == UNKNOWN
    c[unknown] = config.unknown_cost
    out = config.neutral_cost + config.cost_factor * c
    blocked = (data >= INSCRIBED) & ~unknown
    if not config.allow_unknown:
        blocked |= unknown
    out[blocked] = np.inf
    return out


def _nearest_passable(cost: np.ndarray, ij: tuple[int, int], radius_cells: int) -> tuple[int, int] | None:
    """The passable cell closest to ``ij`` within ``radius_cells`` (None when there is none)."""
    ny, nx = cost.shape
    i0, j0 = ij
    ilo, ihi = max(0, i0 - radius_cells), min(ny, i0 + radius_cells + 1)
    jlo, jhi = max(0, j0 - radius_cells), min(nx, j0 + radius_cells + 1)
    if ilo >= ihi or jlo >= jhi:
        return None
    ii, jj = np.mgrid[ilo:ihi, jlo:jhi]
    d2 = (ii - i0) ** 2 + (jj - j0) ** 2
    ok = np.isfinite(cost[ilo:ihi, jlo:jhi]) & (d2 <= radius_cells**2)
    if not ok.any():
        return None
    k = np.argmin(np.where(ok, d2, np.iinfo(np.int64).max))
    return int(ii.flat[k]), int(jj.flat[k])


def astar_grid(
    cost: np.ndarray,
    start: tuple[int, int],
    goal: tuple[int, int],
    *,
    max_expansions: int = 10_000_000,
    search_margin_cells: float = 20.0,
) -> tuple[list[tuple[int, int]] | None, float, int]:
    """A* over an (ny, nx) per-cell entry cost grid (``inf`` = impassable), 8-connected, no corner cutting.

    Returns (cells from start to goal or None, path cost, number of settled cells). The start cell itself
    may be impassable (the robot is already there). Runs the exact compiled search of
    :mod:`stack.planning.grid_search` (the optimum: no heuristic inflation);
    ``search_margin_cells``: detour (cells) of the first ellipse.
    """
    return reduced_cost_astar(
        cost, start, goal, first_excess_cells=search_margin_cells, max_settled=max_expansions
    )


class AStarPlanner:
    """Grid A* global planner with goal tolerance, smoothing and replanning triggers."""

    def __init__(self, config: AStarConfig | None = None) -> None:
        self.config = config if config is not None else AStarConfig()

    def plan(
        self,
        costmap: Costmap,
        start_xy: tuple[float, float],
        goal_xy: tuple[float, float],
        *,
        current: np.ndarray | None = None,
    ) -> GlobalPlan | None:
        """Plan from ``start_xy`` to ``goal_xy`` (metres, costmap frame); None when no path exists.

        A goal outside the map is replaced by the closest border cell (``reaches_goal`` False); an impassable
        goal by the nearest passable cell within ``goal_snap_radius``. ``current``: the path (N, 2) being
        followed towards the same goal; with ``switch_margin`` > 0 it is returned (pruned at the robot,
        ``kept`` True) while it stays valid and the fresh plan is not cheaper by the margin
        (:mod:`stack.planning.hysteresis`). Pass None on a new goal, a blocked path or after a recovery.
        """
        fresh, strict = self._plan_fresh(costmap, start_xy, goal_xy)
        if current is None or self.config.switch_margin <= 0.0 or len(current) < 2:
            return fresh
        return self._hysteresis(
            costmap, start_xy, goal_xy, np.asarray(current, dtype=float), fresh, strict=strict
        )

    def _hysteresis(
        self,
        costmap: Costmap,
        start_xy: tuple[float, float],
        goal_xy: tuple[float, float],
        current: np.ndarray,
        fresh: GlobalPlan | None,
        *,
        strict: np.ndarray | None = None,
    ) -> GlobalPlan | None:
        """``fresh``, or the pruned ``current`` path when the route hysteresis keeps it. ``strict``: the
        clearance-restricted step costs when ``fresh`` was planned on them; the current path is then kept
        only if it meets the same clearance (a path planned while a passage was still unknown is dropped
        once the passage is mapped narrower than ``min_clearance``)."""
        cfg = self.config
        rest, deviation = prune_path(current, start_xy)
        if deviation > cfg.keep_max_deviation or len(rest) < 2:
            return fresh
        if not path_valid(costmap, rest, start_xy, escape_radius=cfg.start_escape_radius):
            return fresh
        if strict is not None and not path_passable(
            strict, costmap, rest, start_xy, escape_radius=cfg.start_escape_radius
        ):
            log.debug(
                "A*: the current path lost its %.2f m clearance, taking the fresh plan", cfg.min_clearance
            )
            return fresh
        cost = step_costs(costmap, cfg)
        cur_cost = path_cost(cost, costmap, rest, goal_xy, neutral=cfg.neutral_cost)
        cur_cost += cfg.neutral_cost * deviation  # the way back onto the path
        fresh_cost = (
            None if fresh is None else path_cost(cost, costmap, fresh.path, goal_xy, neutral=cfg.neutral_cost)
        )
        if not prefer_current(cur_cost, fresh_cost, cfg.switch_margin):
            return fresh
        log.debug("A*: keeping the current path (cost %.0f, fresh %s)", cur_cost, fresh_cost)
        end_dist = float(np.hypot(*(rest[-1] - np.asarray(goal_xy, dtype=float))))
        return GlobalPlan(
            t=costmap.t,
            frame=costmap.frame,
            path=rest.copy(),
            cells=costmap.world_to_cell(rest),
            cost=cur_cost,
            length=polyline_length(rest),
            expanded=0 if fresh is None else fresh.expanded,
            goal=(float(goal_xy[0]), float(goal_xy[1])),
            reaches_goal=end_dist <= cfg.goal_snap_radius + 1e-9,
            kept=True,
        )

    def _plan_fresh(
        self, costmap: Costmap, start_xy: tuple[float, float], goal_xy: tuple[float, float]
    ) -> tuple[GlobalPlan | None, np.ndarray | None]:
        """One A* plan (the clearance-restricted costmap first, then the plain one), and the
        clearance-restricted step costs when the plan was found on them (else None)."""
        cfg = self.config
        plain = step_costs(costmap, cfg)
        if cfg.min_clearance > 0.0:
            keep = (
                (start_xy, cfg.start_escape_radius + cfg.min_clearance),
                (goal_xy, cfg.goal_snap_radius + cfg.min_clearance),
            )
            strict = with_clearance(plain, costmap, cfg.min_clearance, keep=keep)
            out = self._plan_on(strict, costmap, start_xy, goal_xy)
            if out is not None:
                return out, strict
            log.info("A*: no path with %.2f m clearance, planning on the plain costmap", cfg.min_clearance)
        return self._plan_on(plain, costmap, start_xy, goal_xy), None

    def _plan_on(
        self,
        cost: np.ndarray,
        costmap: Costmap,
        start_xy: tuple[float, float],
        goal_xy: tuple[float, float],
    ) -> GlobalPlan | None:
        cfg = self.config
        cost = cost.copy()
        ny, nx = cost.shape
        res = costmap.resolution
        s_ij = costmap.world_to_cell(np.asarray(start_xy))[0]
        g_ij = costmap.world_to_cell(np.asarray(goal_xy))[0]
        if not costmap.in_bounds(s_ij)[0]:
            log.warning("A*: start %s outside the costmap", start_xy)
            return None
        inside = bool(costmap.in_bounds(g_ij)[0])
        g_ij = np.array([np.clip(g_ij[0], 0, ny - 1), np.clip(g_ij[1], 0, nx - 1)])
        self._open_start(cost, costmap.data, (int(s_ij[0]), int(s_ij[1])), res)
        goal_cell = tuple(int(v) for v in g_ij)
        if not np.isfinite(cost[goal_cell]):
            tol_cells = int(math.ceil(cfg.goal_snap_radius / res)) if inside else int(math.ceil(3.0 / res))
            goal_cell = _nearest_passable(cost, goal_cell, tol_cells)
            if goal_cell is None:
                log.info("A*: goal %s impassable and no free cell within tolerance", goal_xy)
                return None
        cells, total, expanded = self._search(cost, (int(s_ij[0]), int(s_ij[1])), goal_cell, res)
        if cells is None:
            return None
        cells_arr = np.asarray(cells, dtype=int)
        pts = costmap.cell_to_world(cells_arr)
        pts[0] = start_xy
        end_dist = float(np.hypot(*(pts[-1] - np.asarray(goal_xy, dtype=float))))
        if inside and np.isfinite(cost[tuple(costmap.world_to_cell(np.asarray(goal_xy))[0])]):
            pts[-1] = goal_xy
            end_dist = 0.0
        if cfg.smooth:
            pts = smooth_path(costmap, pts, cost=cost)
        pts = resample_path(pts, cfg.path_resolution)
        length = polyline_length(pts)
        return GlobalPlan(
            t=costmap.t,
            frame=costmap.frame,
            path=pts,
            cells=cells_arr,
            cost=float(total) * res,
            length=length,
            expanded=expanded,
            goal=(float(goal_xy[0]), float(goal_xy[1])),
            reaches_goal=end_dist <= cfg.goal_snap_radius + 1e-9,
        )

    def _search(
        self, cost: np.ndarray, s: tuple[int, int], g: tuple[int, int], res: float
    ) -> tuple[list[tuple[int, int]] | None, float, int]:
        """Exact search; the first ellipse admits a ``search_margin`` detour, grown until it holds a path."""
        cfg = self.config
        return astar_grid(
            cost, s, g, max_expansions=cfg.max_expansions, search_margin_cells=cfg.search_margin / res
        )

    def _open_start(self, cost: np.ndarray, data: np.ndarray, s_ij: tuple[int, int], res: float) -> None:
        """Let the robot leave an inscribed zone: inscribed cells near the start become passable."""
        if np.isfinite(cost[s_ij]):
            return
        rc = int(math.ceil(self.config.start_escape_radius / res))
        ny, nx = cost.shape
        i0, j0 = s_ij
        ilo, ihi = max(0, i0 - rc), min(ny, i0 + rc + 1)
        jlo, jhi = max(0, j0 - rc), min(nx, j0 + rc + 1)
        ii, jj = np.mgrid[ilo:ihi, jlo:jhi]
        escape = ((ii - i0) ** 2 + (jj - j0) ** 2 <= rc**2) & (data[ilo:ihi, jlo:jhi] == INSCRIBED)
        high = self.config.neutral_cost + self.config.cost_factor * 252.0
        cost[ilo:ihi, jlo:jhi][escape] = high
        if data[s_ij] == LETHAL:
            cost[s_ij] = high

    def needs_replan(
        self,
        plan: GlobalPlan | None,
        costmap: Costmap,
        t: float,
        goal_xy: tuple[float, float],
        robot_xy: tuple[float, float] | None = None,
    ) -> bool:
        """Whether to replan: no plan, a new goal, the periodic ``replan_rate_hz`` tick or a blocked path."""
        if plan is None:
            return True
        if math.hypot(plan.goal[0] - goal_xy[0], plan.goal[1] - goal_xy[1]) > 1e-6:
            return True
        if t - plan.t >= 1.0 / self.config.replan_rate_hz - 1e-9:
            return True
        return path_blocked(costmap, plan.path, from_xy=robot_xy)


def with_clearance(
    cost: np.ndarray,
    costmap: Costmap,
    clearance: float,
    *,
    keep: tuple[tuple[tuple[float, float], float], ...] = (),
) -> np.ndarray:
    """A copy of the step costs with every cell closer than ``clearance`` (m) to a lethal cell impassable,
    except inside the ``keep`` discs ((x, y), radius) (around the start and the goal, so the robot can leave
    and reach them)."""
    lethal = costmap.data == LETHAL
    out = cost.copy()
    if not lethal.any():
        return out
    near = exact_distance_cells(~lethal) * costmap.resolution < clearance
    if keep:
        ny, nx = costmap.data.shape
        centres = costmap.cell_to_world(np.array([[0, 0]]))[0]
        xs = centres[0] + costmap.resolution * np.arange(nx)
        ys = centres[1] + costmap.resolution * np.arange(ny)
        for (cx, cy), r in keep:
            near &= (xs[None, :] - cx) ** 2 + (ys[:, None] - cy) ** 2 > r * r
    out[near] = np.inf
    return out


def resample_path(path: np.ndarray, spacing: float) -> np.ndarray:
    """Resample a polyline (N, 2) at ``spacing`` metres (keeps both ends)."""
    path = np.asarray(path, dtype=float)
    if len(path) < 2:
        return path.copy()
    seg = np.hypot(*np.diff(path, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 1e-12:
        return path[[0, -1]].copy()
    n = max(2, int(math.ceil(s[-1] / spacing)) + 1)
    q = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(q, s, path[:, 0]), np.interp(q, s, path[:, 1])], axis=1)


def path_blocked(
    costmap: Costmap,
    path: np.ndarray,
    *,
    from_xy: tuple[float, float] | None = None,
    threshold: int = INSCRIBED,
) -> bool:
    """Whether a point of ``path`` (N, 2) ahead of ``from_xy`` lies on a cell >= ``threshold`` (not unknown).

    Points outside the costmap are ignored (the map says nothing there).
    """
    path = np.asarray(path, dtype=float)
    if len(path) == 0:
        return False
    if from_xy is not None:
        k = int(np.argmin(np.hypot(path[:, 0] - from_xy[0], path[:, 1] - from_xy[1])))
        path = path[k:]
    ij = costmap.world_to_cell(path)
    ok = costmap.in_bounds(ij)
    vals = costmap.data[ij[ok, 0], ij[ok, 1]]
    return bool(np.any((vals >= threshold) & (vals != UNKNOWN)))
