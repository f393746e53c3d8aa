"""The viewer's GUI panel, generated from ``stack.config.tunables``: one control per leaf, grouped by
section, every change sent through ``NavStack.patch_params`` (the same validation as ``PATCH /params``)
when the client that made it may command (``allowed``); a refused change is put back."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any

from stack.config import ParamError, Tunable, get_param, tunables
from stack.runtime import NavStack

log = logging.getLogger(__name__)

#: Sections shown in the panel (runner rates and safety stay REST-only).
SECTIONS = ("perception", "ground", "mapping", "planning")
#: Shown first, outside the folders: what an operator tunes while watching the costmap.
FEATURED = (
    "perception.mode",
    "ground.csf.rigidness",
    "ground.csf.cloth_resolution",
    "perception.mono.smoothing_alpha",
    "mapping.costmap.thresholds",
    "mapping.costmap.inflation_radius",
)


def _slider_step(t: Tunable) -> float:
    if t.type == "int":
        return 1
    span = (t.le or 1.0) - (t.ge or 0.0)
    return float(f"{span / 100:.1g}") or 0.01


def slider_range(t: Tunable) -> tuple[float, float, float] | None:
    """``(min, max, step)`` of a bounded numeric tunable's slider, None when it has no two bounds.

    An exclusive bound (the model says ``gt`` / ``lt``) is refused by the validation, so the slider starts
    one step inside it; the current value stays reachable even when it lies closer to the bound than a step.
    """
    if t.type not in ("float", "int") or t.ge is None or t.le is None:
        return None
    step = _slider_step(t)
    lo, hi = float(t.ge), float(t.le)
    if t.exclusive_min:
        lo += step
        if t.value is not None and t.value < lo:
            lo = float(t.value)
    if t.exclusive_max:
        hi -= step
        if t.value is not None and t.value > hi:
            hi = float(t.value)
    return lo, hi, step


def add_control(gui: Any, t: Tunable, on_change: Callable[[str, Any, int | None], None]) -> Any | None:
    """One viser control for a tunable (None for kinds the panel does not edit, e.g. lists);
    ``on_change(key, value, client_id)`` gets every edit with the id of the client that made it."""
    label = t.key.split(".")[-1]
    hint = t.description or t.key
    if t.type == "choice":
        handle = gui.add_dropdown(
            label, tuple(str(c) for c in t.choices), initial_value=str(t.value), hint=hint
        )
    elif t.type == "bool":
        handle = gui.add_checkbox(label, bool(t.value), hint=hint)
    elif (bounds := slider_range(t)) is not None and t.value is not None:
        lo, hi, step = bounds
        handle = gui.add_slider(label, lo, hi, step, t.value, hint=hint)
    elif t.type in ("float", "int") and t.value is not None:
        handle = gui.add_number(label, t.value, hint=hint)
    elif (
        t.type == "list"
        and isinstance(t.value, list)
        and len(t.value) == 1
        and isinstance(t.value[0], int | float)
    ):
        handle = gui.add_number(label, float(t.value[0]), hint=hint)  # single-threshold lists (costmap)

        @handle.on_update
        def _(event, key=t.key, h=handle) -> None:
            on_change(key, [float(h.value)], event.client_id)

        return handle
    else:
        return None

    @handle.on_update
    def _(event, key=t.key, h=handle, kind=t.type) -> None:
        value = h.value
        if kind == "int":
            value = int(round(value))
        on_change(key, value, event.client_id)

    return handle


class ParamPanel:
    """Builds the panel once; ``sync()`` moves the controls to the stack's current values."""

    def __init__(self, gui: Any, nav: NavStack, allowed: Callable[[int | None], bool]):
        self.gui = gui
        self.nav = nav
        self.allowed = allowed
        self.handles: dict[str, Any] = {}
        # the thread moving the controls in sync(): only its own echoes are ignored, a client's edit that
        # arrives on viser's thread pool meanwhile is applied
        self._sync_thread: int | None = None
        self.error = gui.add_markdown("")
        items = [t for t in tunables(nav.config) if t.key.split(".")[0] in SECTIONS]
        by_key = {t.key: t for t in items}
        with gui.add_folder("Live tuning"):
            for key in FEATURED:
                if key in by_key:
                    self._add(by_key[key])
        groups: dict[str, list[Tunable]] = {}
        for t in items:
            if t.key not in FEATURED:
                groups.setdefault(".".join(t.key.split(".")[:2]), []).append(t)
        for group, ts in groups.items():
            with gui.add_folder(group, expand_by_default=False):
                for t in ts:
                    self._add(t)

    def _add(self, t: Tunable) -> None:
        handle = add_control(self.gui, t, self._from_client)
        if handle is not None:
            self.handles[t.key] = handle

    def _from_client(self, key: str, value: Any, client_id: int | None) -> None:
        if self._sync_thread == threading.get_ident():
            return
        if not self.allowed(client_id):
            self.sync()  # viser already moved the control: put it back to the stack's value
            return
        self._changed(key, value)

    def _changed(self, key: str, value: Any) -> None:
        if self._sync_thread == threading.get_ident():
            return
        try:
            if get_param(self.nav.config, key) == value:
                return  # an echo of sync(), or no change
        except ParamError:
            pass
        try:
            self.nav.patch_params({key: value})
            self.error.content = ""
        except ParamError as err:
            self.error.content = f"**{err.key}**: {err.errors[0][1]}"

    def sync(self) -> None:
        """Reflect changes made elsewhere (REST, presets) in the controls."""
        values = {t.key: t.value for t in tunables(self.nav.config)}
        self._sync_thread = threading.get_ident()
        try:
            for key, handle in self.handles.items():
                v = values.get(key)
                if isinstance(v, list):
                    v = v[0] if v else None
                if v is None:
                    continue
                if isinstance(handle.value, str):
                    v = str(v)
                if handle.value != v:
                    handle.value = v
        finally:
            self._sync_thread = None
