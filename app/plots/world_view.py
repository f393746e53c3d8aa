"""Top view of a world like the paper's Fig. 4, with optional trajectories on top.

``draw_world`` paints terrain (hill-shaded height colour map with a colour bar, or a plain flat ground),
obstacles to scale (boxes as rotated rectangles, tree crowns as translucent circles with their collider
trunks as dark dots, rocks as polygons), high grass (green, hatched), the start pose, the goals and the
reference paths (dashed, per-goal colour; unreliable ones dotted and faint). ``draw_trajectories``
overlays driven paths (solid, per-goal colour, an end marker per outcome). Figures are made without
pyplot (Agg canvas), so this works headless and from threads.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.collections import PatchCollection
from matplotlib.colors import LightSource, Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, FancyArrow, Patch, Polygon

from app.plots import palette
from app.plots.palette import TrajectoryEnd, goal_color
from stack.core import RobotModel
from stack.worlds import World, obstacle_footprints


@dataclass(frozen=True)
class Trajectory:
    """A driven path to overlay: ``xy`` (N, 2) odom metres; colour from ``goal`` unless ``color`` is set."""

    xy: np.ndarray
    goal: str | None = None
    color: str | None = None
    label: str = ""
    end: TrajectoryEnd = "none"
    linewidth: float = 1.6
    alpha: float = 0.9


def _goal_colors(world: World) -> dict[str, str]:
    return {name: goal_color(name, k) for k, name in enumerate(world.spec.goals)}


def _draw_terrain(ax: Axes, world: World, *, colorbar: bool) -> None:
    xmin, xmax, ymin, ymax = world.extent()
    if world.heights is None:
        ax.add_patch(
            Polygon(
                [[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]],
                facecolor=palette.FLAT_GROUND,
                edgecolor="none",
                zorder=0,
            )
        )
        return
    t = world.spec.terrain
    h = world.heights.astype(float)
    lim = max(float(np.abs(h).max()), 1e-3)
    norm = Normalize(-lim, lim)
    cmap = "gist_earth"
    # Light from the upper left; row 0 of the heights is the lowest y: flip it (image row 0 = top).
    rgb = LightSource(azdeg=315, altdeg=45).shade(
        h[::-1],
        cmap=_cmap(cmap),
        norm=norm,
        vert_exag=3.0,
        dx=t.resolution,
        dy=t.resolution,
        blend_mode="soft",
    )
    rgb = 0.8 * rgb[..., :3] + 0.2  # lighten so that obstacles and paths stand out
    r = 0.5 * t.resolution
    ax.imshow(
        rgb,
        extent=(xmin - r, xmax + r, ymin - r, ymax + r),
        origin="upper",
        zorder=0,
        interpolation="bilinear",
    )
    if colorbar:
        sm = ScalarMappable(norm=norm, cmap=cmap)
        cb = ax.figure.colorbar(sm, ax=ax, fraction=0.035, pad=0.015)
        cb.set_label("ground height (m)")


def _cmap(name: str):
    from matplotlib import colormaps

    return colormaps[name]


def _draw_obstacles(ax: Axes, world: World) -> None:
    kinds = ("cube", "box", "wall", "rock", "crown", "grass")
    fps = obstacle_footprints(world, include=kinds)
    polys: dict[str, list[Polygon]] = {"cube": [], "box": [], "wall": [], "rock": [], "grass": []}
    crowns = []
    for _oid, kind, shape in fps:
        if kind == "crown":
            crowns.append(Circle(shape[:2], shape[2]))
        else:
            polys[kind].append(Polygon(shape, closed=True))
    styles = {
        "grass": dict(
            facecolor=palette.GRASS_FACE, edgecolor=palette.GRASS_EDGE, hatch="////", alpha=0.85, zorder=2
        ),
        "rock": dict(facecolor=palette.ROCK_FACE, edgecolor=palette.ROCK_EDGE, linewidth=0.8, zorder=3),
        "cube": dict(facecolor=palette.CUBE, edgecolor="black", linewidth=0.5, zorder=3),
        "box": dict(facecolor=palette.BOX, edgecolor="black", linewidth=0.5, zorder=3),
        "wall": dict(facecolor=palette.WALL, edgecolor="black", linewidth=0.5, zorder=3),
    }
    for kind, patches in polys.items():
        if patches:
            ax.add_collection(PatchCollection(patches, match_original=False, **styles[kind]))
    if crowns:
        ax.add_collection(
            PatchCollection(
                crowns,
                facecolor=palette.CROWN_FACE,
                edgecolor=palette.CROWN_EDGE,
                linewidth=0.6,
                alpha=0.45,
                zorder=4,
            )
        )
    trunks = np.array([s for _o, k, s in obstacle_footprints(world, include=("trunk",))]).reshape(-1, 3)
    if len(trunks):
        # Trunks are 6-10 cm: drawn to scale plus a minimum dot size so they stay visible.
        ax.add_collection(
            PatchCollection(
                [Circle(tuple(c[:2]), max(c[2], 0.18)) for c in trunks],
                facecolor=palette.TRUNK,
                edgecolor="none",
                zorder=5,
            )
        )


def _draw_start(ax: Axes, world: World) -> None:
    s = world.spec.start
    ax.add_patch(
        Polygon(
            RobotModel().footprint_at(s.x, s.y, s.yaw),
            facecolor="white",
            edgecolor=palette.START,
            linewidth=1.0,
            zorder=7,
        )
    )
    L = 2.6
    ax.add_patch(
        FancyArrow(
            s.x,
            s.y,
            L * np.cos(s.yaw),
            L * np.sin(s.yaw),
            width=0.25,
            head_width=0.9,
            head_length=0.8,
            length_includes_head=True,
            color=palette.START,
            zorder=8,
        )
    )


def _draw_reference_paths(
    ax: Axes, world: World, colors: dict[str, str], goals: Sequence[str] | None
) -> None:
    for name, rp in world.spec.reference_paths.items():
        if goals is not None and name not in goals:
            continue
        p = np.asarray(rp.points)
        style = (
            dict(linestyle="--", linewidth=1.8, alpha=0.95)
            if rp.reliable
            else dict(linestyle=":", linewidth=1.5, alpha=0.7)
        )
        ax.plot(p[:, 0], p[:, 1], color=colors[name], zorder=6, **style)


def _draw_goals(ax: Axes, world: World, colors: dict[str, str], goals: Sequence[str] | None) -> None:
    for name, g in world.spec.goals.items():
        if goals is not None and name not in goals:
            continue
        c = colors[name]
        ax.add_patch(
            Circle((g.x, g.y), 2.0, facecolor="none", edgecolor=c, linewidth=1.0, linestyle="-", zorder=9)
        )
        ax.plot(
            g.x,
            g.y,
            marker="*",
            markersize=15,
            color=c,
            markeredgecolor="black",
            markeredgewidth=0.7,
            zorder=10,
        )
        ax.annotate(
            name,
            (g.x, g.y),
            xytext=(7, 7),
            textcoords="offset points",
            fontsize=10,
            fontweight="bold",
            color=c,
            zorder=11,
            bbox=dict(boxstyle="round,pad=0.15", facecolor="white", edgecolor="none", alpha=0.8),
        )


def draw_trajectories(
    ax: Axes, trajectories: Sequence[Trajectory], *, colors: dict[str, str] | None = None
) -> None:
    """Overlay driven paths: solid lines (per-goal colour) and an end marker per outcome."""
    colors = colors or {}
    for k, tr in enumerate(trajectories):
        xy = np.asarray(tr.xy, dtype=float).reshape(-1, 2)
        if len(xy) == 0:
            continue
        c = tr.color or colors.get(tr.goal or "", None) or goal_color(tr.goal or "", k)
        ax.plot(
            xy[:, 0],
            xy[:, 1],
            color=c,
            linewidth=tr.linewidth,
            alpha=tr.alpha,
            solid_capstyle="round",
            zorder=12,
        )
        if tr.end in palette.END_MARKERS:
            m, fc, ms = palette.END_MARKERS[tr.end]
            ax.plot(
                xy[-1, 0], xy[-1, 1], marker=m, markersize=ms, color=fc, markeredgecolor="black", zorder=13
            )


def _obstacle_handles(world: World) -> list:
    """Legend entries of the obstacle kinds the world holds, with their counts."""
    counts = world.counts()
    handles: list = []

    def add(key: str, handle) -> None:
        if counts.get(key, 0):
            handles.append(handle)

    add("cube", Patch(facecolor=palette.CUBE, edgecolor="black", label=f"cube ({counts.get('cube', 0)})"))
    add("box", Patch(facecolor=palette.BOX, edgecolor="black", label=f"box ({counts.get('box', 0)})"))
    add("wall", Patch(facecolor=palette.WALL, label=f"wall ({counts.get('wall', 0)})"))
    add(
        "rock",
        Patch(
            facecolor=palette.ROCK_FACE, edgecolor=palette.ROCK_EDGE, label=f"rock ({counts.get('rock', 0)})"
        ),
    )
    add(
        "tree",
        Patch(
            facecolor=palette.CROWN_FACE,
            edgecolor=palette.CROWN_EDGE,
            alpha=0.5,
            label=f"tree crown ({counts.get('tree', 0)})",
        ),
    )
    add(
        "trees_with_trunk",
        Line2D(
            [],
            [],
            marker="o",
            linestyle="",
            color=palette.TRUNK,
            label=f"trunk collider ({counts['trees_with_trunk']})",
        ),
    )
    add(
        "grass",
        Patch(
            facecolor=palette.GRASS_FACE,
            edgecolor=palette.GRASS_EDGE,
            hatch="////",
            label=f"high grass ({counts['grass']})",
        ),
    )
    return handles


def _goal_handles(world: World) -> list:
    """Legend entries of the goal marker and the reference paths (reliable or not) the world holds."""
    handles = [
        Line2D(
            [],
            [],
            marker="*",
            markersize=12,
            linestyle="",
            color="#777",
            markeredgecolor="black",
            label="goal (2 m radius)",
        )
    ]
    refs = world.spec.reference_paths.values()
    if any(r.reliable for r in refs):
        handles.append(Line2D([], [], linestyle="--", color="#555", label="reference path"))
    if any(not r.reliable for r in refs):
        handles.append(Line2D([], [], linestyle=":", color="#555", label="reference path (unreliable)"))
    return handles


def _trajectory_handles(trajectories: Sequence[Trajectory]) -> list:
    """Legend entries of the trajectory line and of each way a drawn trajectory ended."""
    handles = [Line2D([], [], linestyle="-", color="#555", linewidth=1.6, label="trajectory")]
    for end in sorted({t.end for t in trajectories} & set(palette.END_MARKERS)):
        m, fc, ms = palette.END_MARKERS[end]
        handles.append(
            Line2D(
                [],
                [],
                marker=m,
                markersize=ms * 0.8,
                linestyle="",
                color=fc,
                markeredgecolor="black",
                label=end,
            )
        )
    return handles


def _legend(
    ax: Axes, world: World, colors: dict[str, str], trajectories: Sequence[Trajectory], show_goals: bool
) -> None:
    handles = _obstacle_handles(world)
    handles.append(
        Line2D(
            [], [], marker=r"$\rightarrow$", markersize=14, linestyle="", color=palette.START, label="start"
        )
    )
    if show_goals and world.spec.goals:
        handles += _goal_handles(world)
    if trajectories:
        handles += _trajectory_handles(trajectories)
    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.08),
        ncol=min(5, len(handles)),
        fontsize=8.5,
        frameon=False,
    )


def draw_world(
    ax: Axes,
    world: World,
    *,
    goals: bool = True,
    reference_paths: bool = True,
    only_goals: Sequence[str] | None = None,
    colorbar: bool = True,
    legend: bool = True,
    trajectories: Sequence[Trajectory] = (),
) -> dict[str, str]:
    """Draw ``world`` (and optional ``trajectories``) on ``ax``; returns the per-goal colours used.

    ``only_goals``: restrict goals, reference paths to these names.
    """
    colors = _goal_colors(world)
    _draw_terrain(ax, world, colorbar=colorbar)
    _draw_obstacles(ax, world)
    if goals and reference_paths:
        _draw_reference_paths(ax, world, colors, only_goals)
    _draw_start(ax, world)
    if trajectories:
        draw_trajectories(ax, trajectories, colors=colors)
    if goals:
        _draw_goals(ax, world, colors, only_goals)
    xmin, xmax, ymin, ymax = _view_bounds(world)
    pad = 1.0
    ax.set_xlim(xmin - pad, xmax + pad)
    ax.set_ylim(ymin - pad, ymax + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, odom)")
    ax.set_ylabel("y (m, odom)")
    ax.grid(True, color="#000000", alpha=0.08, linewidth=0.6)
    ax.set_axisbelow(False)
    if legend:
        _legend(ax, world, colors, trajectories, goals)
    return colors


def _view_bounds(world: World) -> tuple[float, float, float, float]:
    """Terrain extent grown to hold every obstacle footprint (the arena walls may stick out)."""
    xmin, xmax, ymin, ymax = world.extent()
    for _oid, _kind, shape in obstacle_footprints(world, include=("cube", "box", "wall", "rock", "grass")):
        xmin, ymin = min(xmin, shape[:, 0].min()), min(ymin, shape[:, 1].min())
        xmax, ymax = max(xmax, shape[:, 0].max()), max(ymax, shape[:, 1].max())
    return float(xmin), float(xmax), float(ymin), float(ymax)


def world_figure(
    world: World,
    *,
    trajectories: Sequence[Trajectory] | None = None,
    goals: bool = True,
    reference_paths: bool = True,
    only_goals: Sequence[str] | None = None,
    title: str | None = None,
    legend: bool = True,
    width_in: float = 10.0,
) -> Figure:
    """A ready ``Figure`` (Agg canvas attached) with the world's top view."""
    xmin, xmax, ymin, ymax = _view_bounds(world)
    aspect = (ymax - ymin + 2) / (xmax - xmin + 2)
    fig = Figure(figsize=(width_in, width_in * aspect * 0.9 + 1.4), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw_world(
        ax,
        world,
        goals=goals,
        reference_paths=reference_paths,
        only_goals=only_goals,
        legend=legend,
        trajectories=trajectories or (),
    )
    ax.set_title(title if title is not None else f"world '{world.name}'", fontsize=12)
    return fig


def save_world_png(
    world: World,
    path: str | Path,
    *,
    trajectories: Sequence[Trajectory] | None = None,
    goals: bool = True,
    reference_paths: bool = True,
    only_goals: Sequence[str] | None = None,
    title: str | None = None,
    legend: bool = True,
    dpi: int = 150,
) -> Path:
    """Render the top view to a PNG at ``path`` (parent folders created); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = world_figure(
        world,
        trajectories=trajectories,
        goals=goals,
        reference_paths=reference_paths,
        only_goals=only_goals,
        title=title,
        legend=legend,
    )
    fig.savefig(path, dpi=dpi, bbox_inches="tight", pad_inches=0.15)
    return path
