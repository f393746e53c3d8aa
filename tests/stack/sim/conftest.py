"""Small worlds built in code for the simulator tests."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from stack.worlds import World, parse_world


def make_world(obstacles: list[dict] | None = None, grass: list[dict] | None = None, **terrain) -> World:
    """A flat 60 x 60 m world (or ``terrain`` overrides) with the given obstacles and grass patches."""
    data = {
        "name": "test",
        "terrain": terrain or {"kind": "flat", "extent": [-30.0, 30.0, -30.0, 30.0], "height": 0.0},
        "obstacles": obstacles or [],
        "grass": grass or [],
    }
    return parse_world(data)


@pytest.fixture
def world_factory() -> Callable[..., World]:
    """``make_world`` as a fixture."""
    return make_world
