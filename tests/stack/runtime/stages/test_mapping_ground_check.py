"""The mapping stage reports the ground filter's terrain regime and footprint check in its status."""

from __future__ import annotations

import logging

import numpy as np

from stack.config import apply_params, load_preset
from stack.core.messages import LETHAL, PointCloud, RobotState
from stack.core.transforms import Pose3D
from stack.runtime.mailbox import Sample
from stack.runtime.stage import Inputs
from stack.runtime.stages.mapping import MappingStage
from tests.stack.ground.terrains import SIZE, surface, terrain_with_obstacles

CREST = (SIZE / 2 + 3.5, SIZE / 2)  # near a crest of the rolling terrain


def _step(stage: MappingStage, points: np.ndarray, t: float) -> dict:
    z = float(surface(np.array([CREST]), 0.5)[0])
    state = RobotState(t, Pose3D(CREST[0], CREST[1], z + stage.config.robot.base_height))
    cloud = PointCloud(t=t, frame="odom", points=points.astype(np.float32))
    samples = {"cloud": Sample(cloud, t, 1), "state": Sample(state, t, 1)}
    return stage.step(Inputs(samples, t, frozenset(samples)), t)


def test_a_cloth_under_the_robot_is_flagged_in_the_status_and_the_adaptive_one_is_not(caplog) -> None:
    points, _ = terrain_with_obstacles(0.5)
    stage = MappingStage(load_preset("sim-tuned"))  # the flat-terrain cloth, no world override
    stage.setup()
    with caplog.at_level(logging.WARNING, logger="stack.mapping.pipeline"):
        _step(stage, points, 0.0)
        _step(stage, points, 0.1)
    status = stage.info()["ground_filter"]
    assert status["check"] == "flagged" and status["regime"] == "configured"
    assert "footprint" in status["reason"] and status["lethal_fraction"] > 0.9
    assert len([r for r in caplog.records if "ground filter check flagged" in r.message]) == 1  # on change

    adaptive = apply_params(
        load_preset("sim-tuned"), {"ground.csf.adaptive": True, "ground.csf.footprint_check": "recover"}
    )
    stage = MappingStage(adaptive)
    stage.setup()
    out = _step(stage, points, 0.0)["map"]
    status = stage.info()["ground_filter"]
    assert status["regime"] == "terrain" and status["check"] == "ok" and status["reason"] is None
    assert status["terrain"]["roughness_m"] > 0.1
    local = out.output.local
    ij = np.floor((np.array(CREST) - np.asarray(local.origin)) / local.resolution).astype(int)
    around = local.data[ij[1] - 3 : ij[1] + 4, ij[0] - 3 : ij[0] + 4]  # sparse points: some cells unknown
    assert (around != LETHAL).all() and (around == 0).sum() >= 10
