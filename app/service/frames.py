"""Costmap stream frames: the newest map, robot pose, paths and goal, encoded once per map version."""

from __future__ import annotations

import threading
from typing import Any, Literal

from app.service.encoding import (
    Layer,
    band_and_candidates,
    costmap_meta,
    costmap_png,
    costmap_raw_b64,
    select_layer,
    xy_list,
)
from stack.runtime import NavStack, plain

Format = Literal["png", "raw"]


class FrameCache:
    """Encodes the newest costmap at most once per (mailbox version, layer, format), for every client."""

    def __init__(self, nav: NavStack):
        self.nav = nav
        self._lock = threading.Lock()
        self._cache: dict[tuple[str, str], tuple[int, dict[str, Any]]] = {}

    def map_version(self) -> int:
        return self.nav.bus["map"].version

    def cached(self, layer: Layer, fmt: Format) -> bool:
        """True when the newest map is already encoded for (layer, fmt) (``image`` is then cheap)."""
        hit = self._cache.get((layer, fmt))
        return hit is not None and hit[0] == self.map_version()

    def image(self, layer: Layer, fmt: Format) -> tuple[int, dict[str, Any]] | None:
        """(map version, {meta..., png | data}) of the newest costmap, None before the first map."""
        sample = self.nav.bus["map"].latest()
        if sample is None:
            return None
        key = (layer, fmt)
        with self._lock:
            hit = self._cache.get(key)
            if hit is not None and hit[0] == sample.version:
                return hit
        cm = select_layer(sample.value, layer)
        body = costmap_meta(cm)
        if fmt == "png":
            import base64

            body["png"] = base64.b64encode(costmap_png(cm)).decode("ascii")
        else:
            body["encoding"] = "zlib+base64 uint8, row 0 = min y"
            body["data"] = costmap_raw_b64(cm)
        entry = (sample.version, body)
        with self._lock:
            self._cache[key] = entry
        return entry

    def overlay(self) -> dict[str, Any]:
        """Robot pose, global path, TEB band and candidates, goal (small: sent with every frame)."""
        nav = self.nav
        state = nav.latest("state")
        gp = nav.latest("global_plan")
        band, cands = band_and_candidates(nav.latest("local_plan"))
        goal = nav.current_goal()
        cmd = nav.latest("cmd")
        return {
            "robot": None
            if state is None
            else {"x": state.pose.x, "y": state.pose.y, "yaw": state.pose.yaw, "v": state.v, "t": state.t},
            "global_path": None if gp is None else xy_list(gp.path),
            "band": band,
            "candidates": cands,
            "goal": None if goal is None else plain(goal),
            "cmd": None if cmd is None else {"v": cmd.v, "omega": cmd.omega, "reason": cmd.reason},
            "mode": nav.mode,
        }

    def frame(self, layer: Layer, fmt: Format) -> tuple[int, dict[str, Any]] | None:
        """A full stream frame (image + overlay), None before the first map."""
        img = self.image(layer, fmt)
        if img is None:
            return None
        version, body = img
        return version, {
            "type": "costmap",
            "layer": layer,
            "format": fmt,
            "version": version,
            **body,
            **self.overlay(),
        }
