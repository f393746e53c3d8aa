"""Costmap and plan encodings for the wire: PNG (operator colours), compressed raw, frame metadata."""

from __future__ import annotations

import base64
import io
import zlib
from typing import Any, Literal

import numpy as np
from PIL import Image

from stack.core import Costmap

Layer = Literal["local", "global"]


def _palette() -> np.ndarray:
    """RGBA per Nav2 cost value: free light, graded to orange, inscribed red, lethal black, unknown grey."""
    lut = np.zeros((256, 4), dtype=np.uint8)
    ramp = np.linspace(0.0, 1.0, 253)[:, None]
    lut[:253, :3] = ((1 - ramp) * np.array([236, 240, 228]) + ramp * np.array([240, 140, 40])).astype(
        np.uint8
    )
    lut[253, :3] = (200, 40, 40)
    lut[254, :3] = (20, 20, 20)
    lut[255, :3] = (150, 150, 160)
    lut[:, 3] = 255
    return lut


PALETTE = _palette()


def costmap_rgba(costmap: Costmap) -> np.ndarray:
    """(ny, nx, 4) uint8 image with row 0 = the *north* edge (max y), ready to draw as-is."""
    return PALETTE[np.flipud(costmap.data)]


def costmap_png(costmap: Costmap) -> bytes:
    """The coloured costmap as PNG bytes (north up)."""
    buf = io.BytesIO()
    Image.fromarray(costmap_rgba(costmap), "RGBA").save(buf, format="PNG", compress_level=1)
    return buf.getvalue()


def costmap_meta(costmap: Costmap) -> dict[str, Any]:
    """Geometry of a costmap: ``origin`` is the (x, y) of the south-west corner (cell (0, 0))."""
    ny, nx = costmap.data.shape
    return {
        "width": int(nx),
        "height": int(ny),
        "resolution": float(costmap.resolution),
        "origin": [float(costmap.origin[0]), float(costmap.origin[1])],
        "frame": costmap.frame,
        "stamp": float(costmap.t),
    }


def costmap_raw_b64(costmap: Costmap, *, compress: bool = True) -> str:
    """Row-major uint8 values (row 0 = min y, Nav2 convention), zlib-compressed when asked, base64."""
    raw = np.ascontiguousarray(costmap.data, dtype=np.uint8).tobytes()
    return base64.b64encode(zlib.compress(raw, 1) if compress else raw).decode("ascii")


def select_layer(snapshot: Any, layer: Layer) -> Costmap:
    """The local (raw) or global (inflated) costmap of a mapping snapshot."""
    return snapshot.local if layer == "local" else snapshot.global_


def xy_list(arr: Any, max_points: int = 400) -> list[list[float]] | None:
    """An (N, >=2) array as a short list of [x, y] (decimated to ``max_points``)."""
    if arr is None:
        return None
    a = np.asarray(arr, dtype=float)
    if a.ndim != 2 or len(a) == 0:
        return None
    step = max(1, int(np.ceil(len(a) / max_points)))
    idx = np.r_[np.arange(0, len(a), step), len(a) - 1] if step > 1 else np.arange(len(a))
    return np.round(a[np.unique(idx), :2], 3).tolist()


def band_and_candidates(local_plan: Any) -> tuple[list | None, list[list]]:
    """The TEB band (x, y) and the other homotopy candidates' bands from a ``LocalPlanSnapshot``."""
    if local_plan is None:
        return None, []
    plan = local_plan.plan
    band = xy_list(plan.trajectory)
    cands = []
    for c in plan.candidates:
        pts = xy_list(c.band)
        if pts:
            cands.append(pts)
    return band, cands
