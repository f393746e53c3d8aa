"""``NavStack.status()`` sections added beside the stages: shown on every status, read fresh each time, and
never allowed to shadow one of the status's own keys or each other."""

from __future__ import annotations

import json

import pytest

from stack.config import load_preset
from stack.runtime import NavStack
from stack.runtime.navstack import _STATUS_KEYS
from tests.app.fakes import fake_stages


def _nav() -> NavStack:
    config = load_preset("sim-tuned")
    return NavStack(config, runner="stepped", stages=fake_stages(config))


def test_a_section_shows_in_every_status_as_plain_data():
    nav = _nav()
    counts = {"cmd": 0}
    nav.add_status_section("ros2", lambda: {"outputs": {"published": dict(counts)}})
    assert nav.status()["ros2"] == {"outputs": {"published": {"cmd": 0}}}
    counts["cmd"] = 3
    status = nav.status()
    assert status["ros2"]["outputs"]["published"] == {"cmd": 3}
    json.dumps(status)  # what /status sends
    assert status.keys() - {"ros2"} <= _STATUS_KEYS  # every key of its own is reserved


@pytest.mark.parametrize("name", ["drive", "stages", "service", "ros2"])
def test_a_section_never_shadows_a_status_key_or_another_section(name):
    nav = _nav()
    nav.add_status_section("ros2", dict)
    with pytest.raises(ValueError, match=name):
        nav.add_status_section(name, dict)
