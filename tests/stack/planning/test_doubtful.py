"""The optimistic fallback for camera maps: lethal cells seen by the camera only from far away become
passable (expensive) when A* finds no path otherwise; LiDAR cells and close camera cells never do."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from stack.config import apply_params, load_preset
from stack.core import Costmap
from stack.core.messages import INSCRIBED, LETHAL
from stack.planning import inflated_costmap, relax_doubtful
from stack.runtime.snapshots import GoalStatus
from stack.runtime.stage import Inputs
from stack.runtime.stages.planning import GlobalPlannerStage

RES = 0.5


def _wall(nx: int = 60, ny: int = 60, col: int = 30) -> np.ndarray:
    occ = np.zeros((ny, nx), bool)
    occ[:, col] = True  # a wall across the whole map: no way around
    return occ


def test_relax_makes_doubtful_cells_and_their_own_inscribed_disc_passable() -> None:
    occ = np.zeros((40, 40), bool)
    occ[20, 10] = True  # trusted
    occ[20, 14] = True  # doubtful, 2 m away: its inscribed disc (0.6 m) does not reach the trusted cell
    occ[20, 11] = True  # doubtful, next to the trusted one
    cm = inflated_costmap(occ, RES, (0.0, 0.0), inscribed_radius=0.6)
    doubtful = np.zeros_like(occ)
    doubtful[20, 14] = doubtful[20, 11] = True
    out = relax_doubtful(cm, doubtful, 0.6, cost=200)
    assert out is not None and out.data is not cm.data
    assert out.data[20, 10] == LETHAL and out.data[20, 14] == 200
    assert out.data[20, 15] == 200 and out.data[21, 14] == 200  # the doubtful cell's inscribed ring
    assert out.data[20, 11] >= INSCRIBED  # doubtful, but inside the trusted cell's inscribed disc: impassable
    assert out.data[20, 9] == INSCRIBED and out.data[21, 10] == INSCRIBED
    graded = (cm.data > 0) & (cm.data < INSCRIBED)
    assert np.array_equal(out.data[graded], cm.data[graded])  # graded inflation unchanged
    assert relax_doubtful(cm, np.zeros_like(occ), 0.6) is None  # nothing doubtful: nothing to relax
    assert np.array_equal(cm.data, inflated_costmap(occ, RES, (0.0, 0.0), inscribed_radius=0.6).data)


def _inputs(cm: Costmap, view_range: np.ndarray, t: float = 0.0) -> Inputs:
    out = SimpleNamespace(global_=cm, global_view_range=view_range)
    state = SimpleNamespace(pose=SimpleNamespace(x=5.0, y=15.0))
    goal = GoalStatus("g", 25.0, 15.0, "odom", 1.0, "active", 0.0)
    samples = {
        "map": SimpleNamespace(value=SimpleNamespace(global_=cm, output=out), stamp=t),
        "state": SimpleNamespace(value=state, stamp=t),
        "goal": SimpleNamespace(value=goal, stamp=t),
    }
    return Inputs(samples, t, frozenset({"map"}))


@pytest.mark.parametrize("wall_range", [0.0, 5.0, 12.0])
@pytest.mark.parametrize("trust", [0.0, 6.0])
def test_stage_plans_through_a_far_camera_wall_only_with_the_fallback(
    wall_range: float, trust: float
) -> None:
    cfg = apply_params(load_preset("real-params"), {"planning.astar.camera_trust_range": trust})
    stage = GlobalPlannerStage(cfg)
    stage.setup()
    occ = _wall()
    cm = inflated_costmap(occ, RES, (0.0, 0.0), inscribed_radius=cfg.robot.inscribed_radius)
    view_range = np.where(occ, wall_range, 1.0).astype(np.float32)  # 0: a LiDAR wall
    snap = stage.step(_inputs(cm, view_range), 0.0)["global_plan"]
    if trust > 0.0 and wall_range > trust:
        assert snap.status == "ok" and "beyond 6 m" in snap.reason
        assert snap.path[-1] == pytest.approx([25.0, 15.0])
        assert stage.info()["optimistic_plans"] == 1
        assert stage.info()["last_plan"] == f"ok: {snap.reason}"  # the operator sees why it drives on
    else:
        assert snap.status == "no_path" and snap.path is None
        assert stage.info()["optimistic_plans"] == 0
        assert stage.info()["last_plan"].startswith("no_path")
