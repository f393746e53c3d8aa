"""Crown contacts: the footprint meeting the base disc of a crown whose lowest branch is below the body."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from stack.bench.crowns import CrownContacts, LowCrowns, polygon_disc_distance
from stack.core import RobotModel
from stack.core.transforms import Pose3D
from stack.worlds import load_world


def test_polygon_disc_distance_inside_edge_and_outside():
    square = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    d = polygon_disc_distance(square, np.array([[0.0, 0.0], [3.0, 0.0], [2.0, 2.0], [0.5, -1.5]]))
    assert d == pytest.approx([0.0, 2.0, np.sqrt(2.0), 0.5])


def test_low_crowns_of_the_hard_world_are_every_fir():
    world = load_world("hard")
    crowns = LowCrowns.of(world, RobotModel().body_height)
    trees = [o for o in world.spec.obstacles if o.kind == "tree"]
    assert len(crowns.ids) == len(trees) == 43  # every fir's lowest branches are below 1.2 m
    assert len(LowCrowns.of(world, -5.0).ids) == 0


def _state(x: float, y: float = 0.0, yaw: float = 0.0):
    return SimpleNamespace(pose=Pose3D(x, y, 0.0, 0.0, 0.0, yaw))


def test_contacts_count_entries_and_time_under_a_crown():
    robot = RobotModel()
    crowns = LowCrowns(ids=("fir",), xy=np.array([[10.0, 0.0]]), radius=np.array([1.5]))
    obs = CrownContacts(crowns, robot)
    front = robot.x_range[1]
    # approach along x: contact once the footprint's front reaches x = 8.5
    for t, x in enumerate(np.arange(0.0, 8.5 - front - 0.05, 0.5)):
        obs.on_publish("truth_state", _state(x), float(t))
    assert obs.contacts == 0
    obs.on_publish("truth_state", _state(8.5 - front + 0.1), 100.0)
    obs.on_publish("truth_state", _state(9.0), 101.0)  # still inside: the same contact
    obs.on_publish("truth_state", _state(0.0), 103.0)  # out again
    obs.on_publish("map", None, 104.0)  # other topics are ignored
    obs.on_publish("truth_state", _state(10.0, 1.0, 1.0), 105.0)  # a second entry
    assert obs.contacts == 2 and obs.per_crown == {"fir": 2}
    assert obs.record() == {"crown_contacts": 2, "crown_contact_s": 3.0}
