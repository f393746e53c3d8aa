"""Timed-Elastic-Band local planner on synthetic costmaps: free space, obstacle clearance, homotopy classes,
blocked corridor, selection hysteresis, an unreachable goal, stalls and oscillations, and the analytic
Jacobians (the goal check and the recoveries are tested in ``tests/stack/planning/local``)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from stack.core import LETHAL, Costmap, Pose3D, RobotModel, RobotState
from stack.planning import TEBConfig, TEBPlanner
from stack.planning.teb import Band, explore_paths, resize_band, same_class, winding_signature
from stack.planning.teb.costs import evaluate
from stack.planning.teb.obstacles import build_obstacle_field
from stack.planning.teb.optimizer import make_weights, pack

PRESETS = Path(__file__).resolve().parents[4] / "settings" / "presets"
RES = 0.1
ORIGIN = (-10.0, -10.0)


def preset(name: str, **overrides: object) -> TEBConfig:
    data = yaml.safe_load((PRESETS / f"{name}.yaml").read_text())["planning"]["teb"]
    data.update(overrides)
    return TEBConfig(**data)


def grid(
    *discs: tuple[float, float, float], boxes: tuple[tuple[float, float, float, float], ...] = ()
) -> Costmap:
    """A 20 m x 20 m costmap with lethal discs (x, y, r) and boxes (xmin, xmax, ymin, ymax)."""
    n = int(20 / RES)
    yy, xx = np.mgrid[0:n, 0:n]
    x = ORIGIN[0] + (xx + 0.5) * RES
    y = ORIGIN[1] + (yy + 0.5) * RES
    data = np.zeros((n, n), dtype=np.uint8)
    for cx, cy, r in discs:
        data[(x - cx) ** 2 + (y - cy) ** 2 <= r * r] = LETHAL
    for x0, x1, y0, y1 in boxes:
        data[(x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)] = LETHAL
    return Costmap(t=0.0, frame="odom", data=data, resolution=RES, origin=ORIGIN)


def straight_plan(length: float = 9.0) -> np.ndarray:
    return np.stack(
        [np.linspace(0.0, length, int(length / 0.1) + 1), np.zeros(int(length / 0.1) + 1)], axis=1
    )


def state(x: float = 0.0, y: float = 0.0, yaw: float = 0.0, v: float = 0.0) -> RobotState:
    return RobotState(t=0.0, pose=Pose3D(x=x, y=y, yaw=yaw), v=v)


def footprint_clearance(band: np.ndarray, cx: float, cy: float, r: float) -> float:
    """Smallest distance (m) from the footprint rectangles at the band's poses to a disc obstacle."""
    hx, hy = RobotModel().half_length, RobotModel().half_width
    s = np.linspace(-1.0, 1.0, 21)
    edge = np.concatenate(
        [
            np.stack([hx * s, np.full_like(s, hy)], 1),
            np.stack([hx * s, np.full_like(s, -hy)], 1),
            np.stack([np.full_like(s, hx), hy * s], 1),
            np.stack([np.full_like(s, -hx), hy * s], 1),
        ]
    )
    best = math.inf
    for x, y, th in band:
        c, si = math.cos(th), math.sin(th)
        px = x + c * edge[:, 0] - si * edge[:, 1]
        py = y + si * edge[:, 0] + c * edge[:, 1]
        best = min(best, float(np.min(np.hypot(px - cx, py - cy))) - r)
    return best


def run(planner: TEBPlanner, cm: Costmap, st: RobotState, cycles: int = 3, plan: np.ndarray | None = None):
    plan = straight_plan() if plan is None else plan
    out = None
    for _ in range(cycles):
        out = planner.step(st, plan, cm, t=0.0)
    return out


def test_presets_load_into_config() -> None:
    for name in ("sim-tuned", "real-params"):
        data = yaml.safe_load((PRESETS / f"{name}.yaml").read_text())["planning"]["teb"]
        cfg = TEBConfig(**data)
        assert cfg.dt_ref == 0.3
    assert preset("sim-tuned").max_number_classes == 3
    assert preset("real-params").max_number_classes == 2


def test_free_space_reaches_local_goal_near_max_speed_with_nonholonomic_band() -> None:
    cfg = preset("real-params", max_global_plan_lookahead_dist=8.0, free_goal_vel=True)
    planner = TEBPlanner(cfg)
    out = run(planner, grid(), state(v=cfg.max_vel_x), cycles=3)
    assert out.status == "ok" and out.reason == ""
    band, dts = out.trajectory, out.dts
    assert np.allclose(band[-1, :2], [8.0, 0.0], atol=1e-6)  # ends at the local goal
    seg = np.hypot(*np.diff(band[:, :2], axis=0).T)
    v = seg / dts
    assert float(np.sum(seg) / np.sum(dts)) >= 0.9 * cfg.max_vel_x
    assert np.all(v <= cfg.max_vel_x + 0.05)
    th = band[:, 2]
    d = np.diff(band[:, :2], axis=0)
    nh = (np.cos(th[:-1]) + np.cos(th[1:])) * d[:, 1] - (np.sin(th[:-1]) + np.sin(th[1:])) * d[:, 0]
    assert np.all(np.abs(nh) <= 0.02 * seg + 1e-6)
    assert out.cmd.v == pytest.approx(cfg.max_vel_x, rel=0.1)
    assert abs(out.cmd.omega) < 0.05


@pytest.mark.parametrize("name", ["sim-tuned", "real-params"])
def test_single_obstacle_on_the_line_is_avoided_with_clearance(name: str) -> None:
    cfg = preset(name, max_global_plan_lookahead_dist=7.0)
    obstacle = (3.5, 0.1, 0.4)
    planner = TEBPlanner(cfg)
    out = run(planner, grid(obstacle), state(v=1.0), cycles=4)
    assert out.status == "ok"
    clearance = footprint_clearance(out.trajectory, *obstacle)
    assert clearance >= cfg.min_obstacle_dist - 0.05
    assert out.cmd.v > 0.0
    lateral = out.trajectory[np.argmin(np.abs(out.trajectory[:, 0] - obstacle[0])), 1]
    assert abs(lateral) > obstacle[2] + RobotModel().half_width


def test_two_obstacles_with_a_gap_give_distinct_homotopy_classes() -> None:
    cfg = preset("sim-tuned", max_global_plan_lookahead_dist=6.0)
    planner = TEBPlanner(cfg)
    out = run(planner, grid((3.0, 1.6, 0.4), (3.0, -1.6, 0.4)), state(v=1.0), cycles=2)
    assert out.status == "ok"
    assert len(out.candidates) >= 2
    sigs = [c.signature for c in out.candidates]
    for i in range(len(sigs)):
        for j in range(i + 1, len(sigs)):
            assert not same_class(sigs[i], sigs[j])
    # The candidates pass the obstacle pair at different lateral positions (left / through / right).
    at = [c.band[np.argmin(np.abs(c.band[:, 0] - 3.0)), 1] for c in out.candidates]
    assert max(at) - min(at) > 1.5


def test_winding_signature_tells_left_from_right() -> None:
    reps = np.array([[2.0, 0.0]])
    left = np.array([[0.0, 0.0], [2.0, 1.0], [4.0, 0.0]])
    right = np.array([[0.0, 0.0], [2.0, -1.0], [4.0, 0.0]])
    other = np.array([[0.0, 0.0], [2.0, 2.0], [4.0, 0.0]])
    sl, sr = winding_signature(left, reps), winding_signature(right, reps)
    assert sl[0] == pytest.approx(-math.pi, abs=1e-6) and sr[0] == pytest.approx(math.pi, abs=1e-6)
    assert not same_class(sl, sr)
    assert same_class(sl, winding_signature(other, reps))


def test_explore_paths_finds_left_right_and_through() -> None:
    cm = grid((3.0, 1.8, 0.4), (3.0, -1.8, 0.4))
    fld = build_obstacle_field(cm, (0.0, 0.0), 0.0, 9.0)
    paths = explore_paths(
        np.zeros(2),
        np.array([6.0, 0.0]),
        fld,
        clearance=0.7,
        keypoint_offset=1.2,
        corridor_width=3.0,
        max_obstacles=6,
    )

    def side(path: np.ndarray) -> str:
        """Where the path crosses x = 3 (the discs' column): above, between or below the two discs."""
        y = float(np.interp(3.0, path[:, 0], path[:, 1]))
        return "left" if y > 1.8 else "right" if y < -1.8 else "through"

    assert all(np.all(np.diff(p[:, 0]) > 0) for p in paths)  # monotone in x: one crossing of x = 3
    assert {side(p) for p in paths} == {"left", "right", "through"}


def test_blocked_corridor_gives_zero_command_and_reason() -> None:
    cfg = preset("sim-tuned")
    cm = grid(boxes=((-10.0, 10.0, 2.0, 2.6), (-10.0, 10.0, -2.6, -2.0), (2.0, 2.4, -10.0, 10.0)))
    planner = TEBPlanner(cfg)
    out = run(planner, cm, state(v=0.5), cycles=2)
    assert out.status == "failed"
    assert out.reason == "no_feasible_trajectory"
    assert out.cmd.v == 0.0 and out.cmd.omega == 0.0 and out.cmd.reason == "no_feasible_trajectory"


def test_selection_hysteresis_keeps_the_class_over_20_noisy_cycles() -> None:
    cfg = preset("sim-tuned", max_global_plan_lookahead_dist=6.0)
    cm = grid((3.0, 0.0, 0.4))
    planner = TEBPlanner(cfg)
    rng = np.random.default_rng(4)
    sides = []
    for _ in range(20):
        st = state(y=float(rng.normal(0, 0.03)), yaw=float(rng.normal(0, 0.02)), v=1.0)
        out = planner.step(st, straight_plan(), cm, t=0.0)
        assert out.status == "ok"
        assert len(out.candidates) >= 2
        sides.append(np.sign(out.trajectory[np.argmin(np.abs(out.trajectory[:, 0] - 3.0)), 1]))
    assert len(set(sides)) == 1


def test_goal_unreachable_and_no_goal_check_of_its_own() -> None:
    planner = TEBPlanner(preset("sim-tuned"))
    out = planner.step(state(x=8.5), straight_plan(9.0), grid(), t=0.0)
    assert out.status == "ok"  # 0.5 m from the plan's end: the stage's goal checker decides, not TEB
    out = planner.step(state(), np.zeros((0, 2)), grid(), t=0.0)
    assert out.status == "failed" and out.reason == "goal_unreachable" and out.cmd.v == 0.0
    out = planner.step(state(x=-0.5), straight_plan(1.5), grid((1.5, 0.0, 0.5)), t=0.0)
    assert out.reason == "goal_unreachable"


def test_failures_are_reported_not_recovered() -> None:
    """A blocked corridor: TEB reports each failed cycle (the recoveries around it are not its own)."""
    cm = grid(boxes=((-10.0, 10.0, 2.0, 2.6), (-10.0, 10.0, -2.6, -2.0), (1.5, 1.9, -10.0, 10.0)))
    planner = TEBPlanner(preset("sim-tuned"))
    for _ in range(6):
        out = planner.step(state(), straight_plan(), cm, t=0.0)
        assert out.status == "failed" and out.recovery == "none" and out.cmd.v == out.cmd.omega == 0.0
    assert out.reason == "no_feasible_trajectory" and out.cmd.reason == "no_feasible_trajectory"


def test_resize_keeps_gaps_near_dt_ref() -> None:
    poses = np.column_stack([np.linspace(0, 6, 4), np.zeros(4), np.zeros(4)])
    band = Band(poses=poses, dts=np.array([1.0, 0.9, 0.05]))
    for _ in range(4):
        resize_band(band, 0.3, 0.1, 3, 100)
    assert np.all(band.dts <= 0.4 + 1e-9)
    assert band.poses[0, 0] == 0.0 and band.poses[-1, 0] == 6.0


def test_analytic_jacobian_matches_finite_differences() -> None:
    cfg = preset("real-params", weight_shortest_path=1.0, weight_viapoint=2.0)
    rng = np.random.default_rng(1)
    cm = grid((2.0, 0.6, 0.5))
    fld = build_obstacle_field(cm, (0.0, 0.0), 0.0, 8.0)
    bands = []
    for k in range(2):
        n = 7 + k
        xy = np.column_stack([np.linspace(0, 4, n), rng.normal(0, 0.3, n)])
        th = rng.normal(0, 0.3, n)
        bands.append(Band(poses=np.column_stack([xy, th]), dts=rng.uniform(0.2, 0.5, n - 1)))
    X, batch = pack(bands, 0.7, 0.1, np.array([[1.0, 0.2], [3.0, -0.1]]), 0.3)
    w = make_weights(cfg, 2.0, RobotModel())
    blocks, _ = evaluate(X, batch, w, fld)
    free = batch.free.reshape(X.shape)
    h = 1e-6
    for var in [(2, 0), (2, 1), (2, 2), (3, 3), (9, 1), (10, 2)]:
        Xp, Xm = X.copy(), X.copy()
        Xp[var] += h
        Xm[var] -= h
        bp, _ = evaluate(Xp, batch, w, fld)
        bm, _ = evaluate(Xm, batch, w, fld)
        col = 4 * var[0] + var[1]
        assert free[var] == 1.0
        for bl, blp, blm in zip(blocks, bp, bm, strict=True):
            num = (blp.r - blm.r) / (2 * h)
            W = bl.J.shape[2]
            local = col - bl.start
            inside = (local >= 0) & (local < W)
            ana = np.zeros_like(bl.r)
            ana[inside] = bl.J[inside, :, local[inside]]
            assert np.allclose(ana, num, atol=1e-4 * max(1.0, float(np.abs(num).max()))), (var, bl.J.shape)


def test_warm_band_looping_past_the_local_goal_is_reseeded():
    """A warm-start band left behind when the local goal moved back (it runs 5 m past the goal and returns)
    is dropped and re-seeded from the plan; with detour removal off it is kept and the robot crawls."""
    plan = straight_plan(4.0)
    out = (
        np.linspace([0.0, 0.0, 0.0], [7.0, 0.0, 0.0], 15),
        np.linspace([7.0, 0.5, math.pi], [4.0, 0.5, math.pi], 7),
    )
    looping = np.vstack([*out, [[4.0, 0.0, 0.0]]])
    for factor, expect_short in ((2.0, True), (None, False)):
        planner = TEBPlanner(preset("real-params", max_detour_factor=factor))
        planner.bands = [Band(looping.copy(), np.full(len(looping) - 1, 0.3))]
        planner._goal = np.array([4.0, 0.0, 0.0])  # noqa: SLF001 - the previous cycle's local goal
        p = planner.step(state(), plan, grid(), t=0.0)
        length = float(np.sum(np.hypot(*np.diff(p.trajectory[:, :2], axis=0).T)))
        assert p.status == "ok"
        if expect_short:
            assert length < 5.0 and p.cmd.v > 0.3
        else:
            assert length > 6.5


def test_stalled_ok_cycles_reseed_the_bands():
    """An optimiser stuck in a local minimum keeps answering 'ok' with a ~zero command (seen in the medium
    world in front of a narrow passage): after stall_reset_cycles such cycles the warm bands are dropped,
    so the next cycle re-seeds them from the plan; any moving command restarts the count."""
    planner = TEBPlanner(preset("real-params", stall_reset_cycles=4))
    planner.step(state(), straight_plan(), grid(), t=0.0)
    assert planner.bands
    for k in range(3):
        planner._note_stall(0.0, 0.01)  # noqa: SLF001
        assert planner.bands, k
    planner._note_stall(1.0, 0.0)  # noqa: SLF001 - moving: the count restarts
    for _ in range(3):
        planner._note_stall(0.0, 0.0)  # noqa: SLF001
    assert planner.bands and planner.stall_resets == 0
    planner._note_stall(0.0, 0.0)  # noqa: SLF001
    assert planner.bands == [] and planner.stall_resets == 1
    p = planner.step(state(), straight_plan(), grid(), t=0.1)
    assert p.status == "ok" and p.cmd.v > 0.0


def test_obstacle_cost_exponent_lets_the_robot_enter_a_passage_narrower_than_the_clearance():
    """real-params asks for min_obstacle_dist 1.0 m around the footprint; a 2.8 m passage cannot give it. With
    the plain hinge the band first backs away from the entrance (no reverse allowed: zero command, the
    medium-world deadlock); with the released obstacle_cost_exponent 4 the robot drives in at once."""
    cm = grid(boxes=((0.5, 10.0, 1.4, 2.4), (0.5, 10.0, -2.4, -1.4)))
    first = {}
    for exponent in (1.0, 4.0):
        planner = TEBPlanner(preset("real-params", obstacle_cost_exponent=exponent))
        outs = [planner.step(state(), straight_plan(), cm, t=0.1 * k) for k in range(3)]
        assert all(o.status == "ok" for o in outs)
        first[exponent] = [o.cmd.v for o in outs]
    assert first[1.0][0] < 0.05
    assert min(first[4.0]) > 0.8


def test_stall_clearance_lets_the_robot_through_a_gap_narrower_than_the_clearance():
    """A 2.4 m gap cannot give real-params' 1.0 m clearance: after stalls the optimiser's min_obstacle_dist
    drops (x0.5 each, floor 0.2 m) and the robot drives in; after enough moving cycles it is restored."""
    cm = grid(boxes=((0.8, 10.0, 1.2, 2.2), (0.8, 10.0, -2.2, -1.2)))
    planner = TEBPlanner(preset("real-params", stall_clearance_factor=0.5, stall_clearance_restore_cycles=5))
    for _ in range(3):
        planner._lower_clearance()  # noqa: SLF001 - what three stalls / oscillations do
    assert planner.clearance == pytest.approx(0.2)
    outs = [planner.step(state(), straight_plan(), cm, t=0.1 * k) for k in range(6)]
    assert all(o.status == "ok" for o in outs) and outs[-1].cmd.v > 0.5
    assert planner.clearance > 0.2  # raised again after 5 moving cycles
    off = TEBPlanner(preset("real-params", stall_clearance_factor=1.0))  # the paper: never lowered
    off._lower_clearance()  # noqa: SLF001
    assert off.clearance == 1.0


def _drive_with_stuck_band(config: TEBConfig, cycles: int = 60) -> tuple[float, int]:
    """Free space, plan straight north; the warm band is the one a sim-tuned run in the hard world kept for
    20 s (hard 20 m run 1): its first edge sideways of the robot, then a cusp. Integrates the commands at
    12 Hz; returns (distance driven north, stall re-seeds)."""
    plan = np.stack([np.zeros(91), np.linspace(0.0, 9.0, 91)], axis=1)
    planner = TEBPlanner(config)
    planner.step(state(0.0, 0.0, math.pi / 2), plan, grid(), t=0.0)
    band = planner.bands[0]
    band.poses = np.array(
        [
            [0.0, 0.0, 1.59],
            [-0.24, -0.08, 1.54],
            [-0.24, 0.2, 1.66],
            [-0.25, 0.27, 1.68],
            [-0.25, 0.25, 1.63],
            [-0.25, 0.43, 1.47],
            [-0.23, 0.57, 1.42],
            [-0.2, 0.71, 1.37],
            [-0.11, 1.04, 1.31],
            [0.26, 2.21, 1.24],
        ]
    )
    band.dts = np.array([0.28, 0.32, 0.26, 0.28, 0.35, 0.26, 0.26, 0.23, 0.23])
    x, y, yaw, v = 0.0, 0.0, 1.59, 0.0
    dt = 1.0 / 12.0
    for k in range(cycles):
        p = planner.step(state(x, y, yaw, v), plan, grid(), t=k * dt)
        v = p.cmd.v
        x, y, yaw = x + v * math.cos(yaw) * dt, y + v * math.sin(yaw) * dt, yaw + p.cmd.omega * dt
    return y, planner.stall_resets


def test_a_band_stuck_forward_and_back_without_progress_is_reseeded():
    """The stuck band commands -0.5 / -0.5 / +0.9 m/s in turn, so the ~zero-command stall test never fires
    and the robot stays where it is; the no-progress test (24 ok cycles within 0.15 m and 0.2 rad) re-seeds
    the band from the plan and the robot drives off."""
    off = preset("sim-tuned", stall_progress_cycles=None)
    y_off, resets_off = _drive_with_stuck_band(off)
    assert abs(y_off) < 0.3 and resets_off == 0
    y_on, resets_on = _drive_with_stuck_band(preset("sim-tuned"))
    assert resets_on >= 1 and y_on > 1.0


class _AlwaysOscillating:
    def update(self, v: float, w: float) -> bool:
        return True

    def clear(self) -> None:
        pass


@pytest.mark.parametrize("reseed", [True, False])
def test_an_oscillation_drops_the_warm_bands_when_asked(reseed: bool):
    planner = TEBPlanner(preset("real-params", oscillation_reseed=reseed))
    assert planner.step(state(), straight_plan(), grid(), t=0.0).status == "ok"
    assert planner.bands
    planner._osc = _AlwaysOscillating()  # noqa: SLF001
    p = planner.step(state(), straight_plan(), grid(), t=0.1)
    assert p.status == "failed" and p.reason == "oscillating"
    assert (planner.bands == []) is reseed
