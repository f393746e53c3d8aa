"""The panel's sliders never offer a value the validation refuses: an exclusive bound is one step inside."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import pytest

from app.viewer.controls import add_control, slider_range
from stack.config import ParamError, StackConfig, apply_params, tunables


class _Gui:
    """Records the sliders the panel asks for."""

    def __init__(self) -> None:
        self.sliders: dict[str, tuple[float, float, float, Any]] = {}

    def add_slider(self, label, lo, hi, step, value, hint=""):  # noqa: ARG002, PLR0917 (viser's signature)
        self.sliders[label] = (lo, hi, step, value)
        return _Handle(value)

    def add_number(self, label, value, hint=""):  # noqa: ARG002
        return _Handle(value)

    def add_dropdown(self, label, options, initial_value=None, hint=""):  # noqa: ARG002
        return _Handle(initial_value)

    def add_checkbox(self, label, value, hint=""):  # noqa: ARG002
        return _Handle(value)


class _Handle:
    def __init__(self, value: Any) -> None:
        self.value = value

    def on_update(self, fn):
        return fn


EXCLUSIVE = [t for t in tunables(StackConfig()) if t.exclusive_min or t.exclusive_max]


def test_there_are_exclusive_bounds_to_check():
    assert any(t.exclusive_min for t in EXCLUSIVE) and any(t.exclusive_max for t in EXCLUSIVE)


@pytest.mark.parametrize("t", EXCLUSIVE, ids=lambda t: t.key)
def test_slider_ends_are_accepted_values(t):
    gui = _Gui()
    add_control(gui, t, lambda *a: None)
    label = t.key.split(".")[-1]
    if t.value is None:  # no slider without a value (e.g. an optional field left unset)
        assert label not in gui.sliders
        return
    lo, hi, step, _ = gui.sliders[label]
    assert lo < hi and step > 0
    if t.exclusive_min:
        assert lo > t.ge
    if t.exclusive_max:
        assert hi < t.le
    assert lo <= t.value <= hi
    ends = [lo] * t.exclusive_min + [hi] * t.exclusive_max
    for end in ends:  # the end next to the excluded bound passes the same validation as PATCH /params
        apply_params(StackConfig(), {t.key: int(end) if t.type == "int" else end})
    with pytest.raises(ParamError):  # while the excluded bound itself does not
        apply_params(StackConfig(), {t.key: t.ge if t.exclusive_min else t.le})


def test_value_closer_to_the_bound_than_a_step_stays_reachable():
    t = next(t for t in EXCLUSIVE if t.key == "planning.teb.max_vel_x")
    lo, hi, step = slider_range(replace(t, value=0.01))
    assert lo == pytest.approx(0.01) and lo > t.ge and hi == t.le and step > 0.01
