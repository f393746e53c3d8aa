"""The reusable top-view drawing: world layers and trajectory overlays."""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from app.plots import Trajectory, draw_world, save_world_png
from stack.worlds import load_world


def test_draw_world_sets_the_view_and_layers():
    w = load_world("medium")
    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    colors = draw_world(ax, w, legend=False)
    assert set(colors) == {"10m", "20m", "30m"} and len(set(colors.values())) == 3
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    xmin, xmax, ymin, ymax = w.extent()
    assert x0 < xmin and x1 > xmax and y0 < ymin and y1 > ymax
    # Patch collections: rocks, walls, grass, crowns, trunks; one line per reference path.
    assert len(ax.collections) == 5
    assert len([ln for ln in ax.lines if ln.get_linestyle() == ":"]) == 3  # medium's paths are unreliable


def test_trajectories_are_drawn_with_end_markers(tmp_path):
    w = load_world("easy")
    trs = [
        Trajectory(xy=np.array([[0, 0], [5, -3], [10.5, -6.0]]), goal="10m", end="success"),
        Trajectory(xy=np.array([[0, 0], [8, 4]]), goal="20m", end="collision"),
    ]
    plain = save_world_png(w, tmp_path / "plain.png", dpi=40, legend=False)
    over = save_world_png(w, tmp_path / "over.png", trajectories=trs, dpi=40, legend=False)
    a = np.asarray(Image.open(plain).convert("RGB")).astype(int)
    b = np.asarray(Image.open(over).convert("RGB")).astype(int)
    assert a.shape == b.shape
    changed = np.abs(a - b).sum(axis=2) > 60
    assert changed.sum() > 100
    # The collision marker is red.
    red = (b[..., 0] > 200) & (b[..., 1] < 40) & (b[..., 2] < 40)
    assert red.sum() > 10
