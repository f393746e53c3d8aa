"""Top view of a costmap with the robot's track and the plans (the offline replay's picture)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stack.core import Costmap


def save_costmap_png(
    path: Path,
    costmap: Costmap,
    *,
    track: np.ndarray | None = None,
    plan: np.ndarray | None = None,
    band: np.ndarray | None = None,
    goal: tuple[float, float] | None = None,
    title: str = "",
) -> Path:
    """Costs (0 free .. 254 lethal, 255 unknown in grey) with ``track`` (N, 2+), the global ``plan`` (M, 2),
    the local ``band`` (K, 2+) and the ``goal``, in the costmap's frame (m)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = np.asarray(costmap.data, dtype=float)
    shown = np.ma.masked_where(data == 255, data)
    ny, nx = data.shape
    x0, y0 = costmap.origin[0], costmap.origin[1]
    extent = (x0, x0 + nx * costmap.resolution, y0, y0 + ny * costmap.resolution)
    cmap = matplotlib.colormaps["magma_r"].with_extremes(bad="0.8")
    fig, ax = plt.subplots(figsize=(7, 7))
    im = ax.imshow(shown, origin="lower", extent=extent, cmap=cmap, vmin=0, vmax=254, interpolation="nearest")
    fig.colorbar(im, ax=ax, shrink=0.8, label="cost (254 lethal; grey unknown)")
    for xy, style, label in (
        (track, "c-", "robot track"),
        (plan, "g--", "global plan"),
        (band, "b-", "band"),
    ):
        if xy is not None and len(xy):
            arr = np.asarray(xy, dtype=float)
            ax.plot(arr[:, 0], arr[:, 1], style, lw=1.6, label=label)
    if track is not None and len(track):
        ax.plot(track[-1, 0], track[-1, 1], "co", ms=6)
    if goal is not None:
        ax.plot(*goal, "r*", ms=12, label="goal")
    ax.set_aspect("equal")
    ax.set_xlabel(f"x ({costmap.frame}, m)")
    ax.set_ylabel(f"y ({costmap.frame}, m)")
    ax.set_title(title, fontsize=9)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right", fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return path
