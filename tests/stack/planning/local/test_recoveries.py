"""The recoveries shared by every local planner: rotate in place and back up with the footprint clearance
check, the sequence shrink -> rotate -> back up -> re-seed and retry -> abort around a real planner, and the
oscillation detector."""

from __future__ import annotations

import math

import numpy as np

from stack.config import load_preset
from stack.core import LETHAL, Costmap, Pose3D, RobotModel, RobotState, VelocityCommand
from stack.planning import TEBPlanner
from stack.planning.local import (
    LocalPlan,
    OscillationDetector,
    RecoveringPlanner,
    RecoveryConfig,
    backup_command,
    path_ahead,
    rotate_command,
)

RES = 0.1
SIM_TUNED = load_preset("sim-tuned").planning.teb
MODEL = RobotModel()
SAMPLES = MODEL.footprint_samples(0.1)


def grid(*boxes: tuple[float, float, float, float]) -> Costmap:
    """A 20 m x 20 m costmap centred on the origin with lethal boxes (xmin, xmax, ymin, ymax)."""
    n = int(20 / RES)
    yy, xx = np.mgrid[0:n, 0:n]
    x, y = -10.0 + (xx + 0.5) * RES, -10.0 + (yy + 0.5) * RES
    data = np.zeros((n, n), dtype=np.uint8)
    for x0, x1, y0, y1 in boxes:
        data[(x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)] = LETHAL
    return Costmap(t=0.0, frame="odom", data=data, resolution=RES, origin=(-10.0, -10.0))


def dead_end(side: float) -> Costmap:
    """A corridor along +x closed at x = 1.6 m, walls ``side`` m either side of the robot at the origin."""
    return grid((-10.0, 10.0, side, side + 0.5), (-10.0, 10.0, -side - 0.5, -side), (1.6, 2.1, -10.0, 10.0))


ROBOT = np.array([0.0, 0.0, 0.0])
BEHIND = np.array([-5.0, 0.5])  # the path leads back out of the dead end, a little to the left


def test_rotate_in_place_in_a_dead_end_when_the_turn_is_clear() -> None:
    # walls 1.5 m to the sides and 1.6 m ahead: the footprint's corners (1.13 m out) clear them while turning
    w = rotate_command(ROBOT, BEHIND, dead_end(1.5), SAMPLES, 0.5)
    assert w == 0.5  # towards the path, to the left (the error is +pi - atan(0.1))
    assert rotate_command(ROBOT, np.array([-5.0, -0.5]), dead_end(1.5), SAMPLES, 0.5) == -0.5
    assert rotate_command(ROBOT, np.array([5.0, 0.05]), dead_end(1.5), SAMPLES, 0.5) == 0.0  # facing it


def test_rotate_refused_when_the_turning_footprint_would_touch_a_wall() -> None:
    # walls 0.7 m to the sides: the 1.2 m wide robot fits, but turned 0.2 rad a corner reaches 0.78 m
    assert rotate_command(ROBOT, BEHIND, dead_end(0.7), SAMPLES, 0.5) == 0.0


def test_back_up_refused_when_the_cells_behind_are_lethal() -> None:
    cfg = RecoveryConfig(enabled=True)
    assert backup_command(ROBOT, ROBOT, dead_end(1.5), SAMPLES, cfg) == -cfg.backup_vel
    walled = grid((-1.3, -1.1, -10.0, 10.0))  # 0.15 m behind the footprint's rear edge at -0.95 m
    assert backup_command(ROBOT, ROBOT, walled, SAMPLES, cfg) == 0.0
    moved = ROBOT - np.array([cfg.backup_dist, 0.0, 0.0])
    assert backup_command(moved, ROBOT, grid(), SAMPLES, cfg) == 0.0  # backed up far enough


def test_path_ahead_cuts_the_path_at_the_lookahead() -> None:
    path = np.stack([np.linspace(0.0, 10.0, 11), np.zeros(11)], axis=1)
    cut = path_ahead(path, np.array([2.1, 0.3]), 2.5)
    assert cut[0, 0] == 2.0 and np.allclose(cut[-1], [4.5, 0.0]) and len(cut) == 4
    assert np.array_equal(path_ahead(path, np.array([9.0, 0.0]), 5.0), path[9:])


def _state(x: float = 0.0) -> RobotState:
    return RobotState(t=0.0, pose=Pose3D(x=x, y=0.0, yaw=0.0))


STRAIGHT = np.stack([np.linspace(0.0, 9.0, 91), np.zeros(91)], axis=1)


def test_sequence_around_teb_backs_up_reseeds_then_aborts() -> None:
    cfg = RecoveryConfig(enabled=True, after_failures=2, stage_cycles=2)
    cm = grid((-10.0, 10.0, 2.0, 2.6), (-10.0, 10.0, -2.6, -2.0), (1.5, 1.9, -10.0, 10.0))  # blocked corridor
    planner = RecoveringPlanner(TEBPlanner(SIM_TUNED), cfg, robot=MODEL)
    stages, statuses, cmds = [], [], []
    for _ in range(16):
        out = planner.step(_state(), STRAIGHT, cm, t=0.0)
        stages.append(out.recovery)
        statuses.append(out.status)
        cmds.append((out.cmd.v, out.cmd.omega))
    assert stages[:2] == ["none", "shrink_horizon"] and statuses[:2] == ["failed", "recovering"]
    order = [s for k, s in enumerate(stages) if k == 0 or s != stages[k - 1]]
    assert order == ["none", "shrink_horizon", "rotate", "back_up", "aborted"]  # the retry failed: aborted
    assert any(v < 0 for v, _ in cmds)  # it backed up (the space behind is free)
    assert stages[-1] == "aborted" and out.status == "aborted" and out.reason == "no_feasible_trajectory"
    assert out.cmd.v == out.cmd.omega == 0.0
    off = RecoveringPlanner(TEBPlanner(SIM_TUNED), RecoveryConfig(), robot=MODEL)
    for _ in range(6):
        out = off.step(_state(), STRAIGHT, cm, t=0.0)
    assert out.status == "failed" and out.recovery == "none"


class _Scripted:
    """A planner stand-in whose cycles fail while ``fail`` is set; it records the paths and resets."""

    def __init__(self) -> None:
        self.fail, self.paths, self.resets = True, [], 0

    def step(self, state, global_path, local_costmap, *, t):  # noqa: ANN001, ANN201
        self.paths.append(np.asarray(global_path))
        status, v = ("failed", 0.0) if self.fail else ("ok", 1.0)
        reason = "no_feasible_trajectory" if self.fail else ""
        return LocalPlan(
            t, VelocityCommand(t, v, 0.0, reason), np.zeros((0, 3)), np.zeros(0), status=status, reason=reason
        )

    def reset(self) -> None:
        self.resets += 1

    def set_config(self, config) -> None:  # noqa: ANN001
        pass


def test_shrunk_horizon_hands_a_short_path_and_success_resets_the_sequence() -> None:
    inner = _Scripted()
    planner = RecoveringPlanner(inner, RecoveryConfig(enabled=True, after_failures=1), robot=MODEL)
    planner.step(_state(), STRAIGHT, grid(), t=0.0)  # fails: shrink_horizon from now on
    assert planner.sequence.stage == "shrink_horizon" and len(inner.paths[0]) == len(STRAIGHT)
    inner.fail = False
    out = planner.step(_state(), STRAIGHT, grid(), t=0.0)
    assert np.allclose(inner.paths[1][-1], [2.5, 0.0])  # the path cut at the recovery lookahead
    assert out.status == "ok" and planner.sequence.stage == "none" and planner.sequence.failures == 0
    planner.step(_state(), STRAIGHT, grid(), t=0.0)
    assert len(inner.paths[2]) == len(STRAIGHT)


def test_the_planner_is_reseeded_after_the_motions_and_a_failed_retry_aborts() -> None:
    inner = _Scripted()
    cfg = RecoveryConfig(enabled=True, after_failures=1, stage_cycles=1)
    planner = RecoveringPlanner(inner, cfg, robot=MODEL)
    outs = [planner.step(_state(), STRAIGHT, grid(), t=0.0) for _ in range(6)]
    assert [o.recovery for o in outs] == [
        "shrink_horizon",
        "rotate",
        "rotate",
        "back_up",
        "aborted",
        "aborted",
    ]
    assert outs[2].cmd.omega == 0.0  # already facing the path: nothing to rotate
    assert outs[3].cmd.v == -cfg.backup_vel and outs[3].status == "recovering"
    assert inner.resets == 1 and len(inner.paths) == 3  # re-seeded once, then the retry planned (and failed)
    assert outs[-1].status == "aborted" and outs[-1].cmd.v == 0.0


def test_oscillation_detector_flags_sign_flips_at_low_speed() -> None:
    det = OscillationDetector(12, 0.1, 0.1, 3, max_v=1.5, max_omega=1.0)
    flags = [det.update(0.01, 0.5 * (-1) ** k) for k in range(12)]
    assert flags[-1] and not any(flags[:-1])
    det.clear()
    assert not any(det.update(1.0, 0.5 * (-1) ** k) for k in range(12))  # driving: not oscillating
    assert not any(det.update(0.01, 0.3) for _ in range(12))  # turning one way: not oscillating
    assert math.isclose(det.max_v, 1.5)
