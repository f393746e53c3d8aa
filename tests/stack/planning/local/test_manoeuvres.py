"""Tight-spot manoeuvres: the rotation's swept-footprint check, the choice between rotating and reversing
in a dead end, the runner stopping at a blocked motion, and TEB getting out of a dead end it cannot turn in
only with the manoeuvres on."""

from __future__ import annotations

import math

import numpy as np

from stack.config import load_preset
from stack.core import LETHAL, Costmap, Pose3D, RobotModel, RobotState, VelocityCommand
from stack.planning import TEBPlanner
from stack.planning.costmaps import footprint_collides
from stack.planning.local import (
    LocalPlan,
    Manoeuvre,
    ManoeuvreConfig,
    ManoeuvreRunner,
    RecoveringPlanner,
    RecoveryConfig,
    choose_manoeuvre,
    reverse_arc,
    rotation_clear,
)

RES = 0.1
MODEL = RobotModel()
SAMPLES = MODEL.footprint_samples(0.1)
RADIUS = MODEL.circumscribed_radius
CFG = ManoeuvreConfig(enabled=True)
ORIGIN = np.array([0.0, 0.0, 0.0])
BEHIND = np.array([-5.0, 0.0])


def grid(*boxes: tuple[float, float, float, float]) -> Costmap:
    """A 20 m x 20 m costmap centred on the origin with lethal boxes (xmin, xmax, ymin, ymax)."""
    n = int(20 / RES)
    yy, xx = np.mgrid[0:n, 0:n]
    x, y = -10.0 + (xx + 0.5) * RES, -10.0 + (yy + 0.5) * RES
    data = np.zeros((n, n), dtype=np.uint8)
    for x0, x1, y0, y1 in boxes:
        data[(x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)] = LETHAL
    return Costmap(t=0.0, frame="odom", data=data, resolution=RES, origin=(-10.0, -10.0))


def dead_end(side: float, open_behind: float = -10.0) -> Costmap:
    """A corridor along +x closed at x = 1.6 m (0.65 m ahead of the footprint), walls ``side`` m either
    side of the robot at the origin from x = ``open_behind`` on (open space behind that)."""
    return grid(
        (open_behind, 10.0, side, side + 0.5),
        (open_behind, 10.0, -side - 0.5, -side),
        (1.6, 2.1, -10.0, 10.0),
    )


def test_rotation_is_checked_on_the_swept_footprint_not_only_the_disc() -> None:
    # a lethal cell inside the circumscribed disc (1.13 m) at -45 deg, 1.06 m out: turning left to +90 deg
    # never covers it (its rear corner sweeps -148..-58 deg); turning right to -90 deg runs into it
    cm = grid((0.71, 0.79, -0.79, -0.71))
    assert rotation_clear(cm, ORIGIN, math.pi / 2, SAMPLES, RADIUS)
    assert not rotation_clear(cm, ORIGIN, -math.pi / 2, SAMPLES, RADIUS)
    assert rotation_clear(grid(), ORIGIN, -math.pi / 2, SAMPLES, RADIUS)  # nothing near: the disc is free


def test_a_dead_end_wide_enough_to_turn_in_gets_a_rotation() -> None:
    m = choose_manoeuvre(ORIGIN, BEHIND, dead_end(1.5), SAMPLES, circumscribed_radius=RADIUS, cfg=CFG)
    assert m is not None and m.kind == "rotate" and m.distance == 0.0
    assert math.isclose(abs(m.yaw), math.pi)


def test_a_dead_end_too_narrow_to_turn_in_gets_reversing_then_a_rotation() -> None:
    # walls 1.0 m to the sides (the disc needs 1.13 m) from x = -0.5 m on: back out until the turn is clear
    cm = dead_end(1.0, open_behind=-0.5)
    assert not rotation_clear(cm, ORIGIN, math.pi, SAMPLES, RADIUS)
    m = choose_manoeuvre(ORIGIN, BEHIND, cm, SAMPLES, circumscribed_radius=RADIUS, cfg=CFG)
    assert m is not None and m.kind == "reverse" and m.then_rotate
    assert 0.0 < m.distance <= CFG.reverse_dist
    arc = reverse_arc(ORIGIN, m.distance, m.curvature)
    assert not footprint_collides(cm, arc, SAMPLES).any()  # the footprint along the backward arc is free
    assert rotation_clear(cm, arc[-1], m.yaw, SAMPLES, RADIUS)  # and the turn is clear where it ends
    shorter = reverse_arc(ORIGIN, m.distance - 0.1, m.curvature)[-1]
    assert not rotation_clear(cm, shorter, m.yaw, SAMPLES, RADIUS)  # and not before: the shortest reversing


def test_boxed_in_gets_no_manoeuvre() -> None:
    # walls 0.7 m to the sides all along and one 0.15 m behind the footprint's rear edge
    walls = (-10.0, 10.0, 0.7, 1.2), (-10.0, 10.0, -1.2, -0.7), (1.6, 2.1, -10.0, 10.0), (-1.3, -1.1, -9, 9)
    cm = grid(*walls)
    assert choose_manoeuvre(ORIGIN, BEHIND, cm, SAMPLES, circumscribed_radius=RADIUS, cfg=CFG) is None


def test_reversing_stops_when_the_costmap_blocks_the_arc() -> None:
    m = Manoeuvre("reverse", (0.0, 0.0, 0.0), math.pi, 1.0, 0.0, then_rotate=False)
    runner = ManoeuvreRunner(m, CFG, SAMPLES, RADIUS)
    assert runner.command(ORIGIN, grid()) == (-CFG.reverse_vel, 0.0)
    walled = grid((-1.3, -1.1, -10.0, 10.0))  # a wall appeared 0.15 m behind the rear edge
    assert runner.command(ORIGIN, walled) == (0.0, 0.0) and runner.phase == "done"
    far = Manoeuvre("reverse", (0.0, 0.0, 0.0), 0.0, 1.0, 0.0, then_rotate=False)
    done = ManoeuvreRunner(far, CFG, SAMPLES, RADIUS)
    assert done.command(np.array([-1.0, 0.0, 0.0]), grid()) == (0.0, 0.0)  # reversed its distance


def _drive(planner: RecoveringPlanner, cm: Costmap, cycles: int) -> tuple[np.ndarray, bool, set[str]]:
    """Close the loop on a unicycle at 12 Hz with the path leading back out along -x; returns the final
    pose, whether the footprint ever touched a lethal cell, and the statuses seen."""
    x = y = yaw = v = w = 0.0
    dt = 1.0 / 12.0
    path = np.stack([np.linspace(0.0, -6.0, 61), np.zeros(61)], axis=1)
    hit, statuses = False, set()
    for k in range(cycles):
        state = RobotState(t=k * dt, pose=Pose3D(x=x, y=y, yaw=yaw), v=v, omega=w)
        ahead = np.vstack([[x, y], path[path[:, 0] < x - 0.1]]) if x > -5.9 else path[-1:]
        out = planner.step(state, ahead, cm, t=k * dt)
        statuses.add(out.status)
        v, w = out.cmd.v, out.cmd.omega
        x, y, yaw = x + v * math.cos(yaw) * dt, y + v * math.sin(yaw) * dt, yaw + w * dt
        hit = hit or bool(footprint_collides(cm, np.array([x, y, yaw]), SAMPLES)[0])
        if x < -4.0:
            break
    return np.array([x, y, yaw]), hit, statuses


def test_teb_gets_out_of_a_dead_end_it_cannot_turn_in_only_with_the_manoeuvres() -> None:
    # forward-only TEB (the released no-reverse setting) facing the dead end's wall, the path behind it
    teb = load_preset("real-params").planning.teb.model_copy(update={"max_planning_time": 5.0})
    cm = dead_end(1.0, open_behind=-1.0)
    off = RecoveringPlanner(TEBPlanner(teb, robot=MODEL), RecoveryConfig(), robot=MODEL)
    pose, hit, statuses = _drive(off, cm, 24)
    assert np.allclose(pose, 0.0) and statuses == {"failed"} and off.manoeuvres == 0
    on = RecoveringPlanner(TEBPlanner(teb, robot=MODEL), RecoveryConfig(), robot=MODEL, manoeuvre=CFG)
    pose, hit, statuses = _drive(on, cm, 240)
    assert pose[0] < -4.0, pose  # out of the dead end, heading back along the path
    assert abs(math.cos(pose[2]) + 1.0) < 0.2
    assert not hit and on.manoeuvres >= 1 and "recovering" in statuses and "ok" in statuses


class _Stalling:
    """A planner stand-in commanding zero velocity; every ``fail_every``-th cycle fails (0: never)."""

    def __init__(self, fail_every: int) -> None:
        self.fail_every, self.cycles, self.resets = fail_every, 0, 0

    def step(self, state, global_path, local_costmap, *, t):  # noqa: ANN001, ANN201
        self.cycles += 1
        failed = self.fail_every and self.cycles % self.fail_every == 0
        status, reason = ("failed", "oscillating") if failed else ("ok", "")
        pose = np.array([[state.pose.x, state.pose.y, state.pose.yaw]])
        cmd = VelocityCommand(t, 0.0, 0.0, reason)
        return LocalPlan(t, cmd, pose, np.zeros(0), status=status, reason=reason)

    def reset(self) -> None:
        self.resets += 1

    def set_config(self, config) -> None:  # noqa: ANN001
        pass


def test_a_stall_facing_the_path_starts_a_manoeuvre_only_when_cycles_keep_failing_between_ok_ones() -> None:
    ahead = np.stack([np.linspace(0.0, 9.0, 91), np.zeros(91)], axis=1)
    state = RobotState(t=0.0, pose=Pose3D(x=0.0, y=0.0, yaw=0.0))
    quiet = RecoveringPlanner(_Stalling(0), RecoveryConfig(), robot=MODEL, manoeuvre=CFG)
    outs = [quiet.step(state, ahead, grid(), t=0.0) for _ in range(2 * CFG.stall_cycles)]
    assert quiet.manoeuvres == 0 and {o.status for o in outs} == {"ok"}  # facing the path: the planner's
    flaky = RecoveringPlanner(_Stalling(2), RecoveryConfig(), robot=MODEL, manoeuvre=CFG)
    outs = [flaky.step(state, ahead, grid(), t=0.0) for _ in range(CFG.stall_cycles)]
    assert flaky.manoeuvres == 1 and outs[-1].status == "recovering"  # never 2 failures in a row, yet stuck
    assert outs[-1].cmd.v == -CFG.reverse_vel and outs[-1].cmd.reason == "manoeuvre_reverse"
    assert all(o.status != "recovering" for o in outs[:-1])


def test_failing_cycles_while_rocking_on_the_spot_are_a_stall_too() -> None:
    ahead = np.stack([np.linspace(0.0, 9.0, 91), np.zeros(91)], axis=1)
    flaky = RecoveringPlanner(_Stalling(2), RecoveryConfig(), robot=MODEL, manoeuvre=CFG)
    for k in range(CFG.stall_cycles):
        rocking = RobotState(t=0.0, pose=Pose3D(x=0.0, y=0.0, yaw=0.3 * (-1) ** k))  # turning to and fro
        out = flaky.step(rocking, ahead, grid(), t=0.0)
    assert flaky.manoeuvres == 1 and out.status == "recovering"
