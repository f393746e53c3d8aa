"""MPPI local planner: determinism, the softmax update, the kinematic limits, the cost critic's Nav2
semantics, driving a free corridor, steering around an obstacle, and bad inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.core import INSCRIBED, LETHAL, Costmap, Pose3D, RobotModel, RobotState
from stack.planning import footprint_collides, inflated_costmap
from stack.planning.local import GoalChecker
from stack.planning.mppi import (
    Inflation,
    KinematicLimits,
    MPPIConfig,
    MPPIPlanner,
    circumscribed_cost,
    covering_circles,
    footprint_outline,
    rectangle_footprint,
    rollout,
    score_costmap,
    weighted_update,
)
from stack.planning.mppi.critics import path_context
from stack.planning.mppi.dynamics import Rollouts

RES = 0.1
ORIGIN = (-10.0, -10.0)
INFLATION = Inflation(inscribed_radius=0.6, inflation_radius=1.5, cost_scaling_factor=3.0)


def world(*discs: tuple[float, float, float]) -> Costmap:
    """A 20 m x 20 m inflated costmap with lethal discs (x, y, r)."""
    n = int(20 / RES)
    yy, xx = np.mgrid[0:n, 0:n]
    x, y = ORIGIN[0] + (xx + 0.5) * RES, ORIGIN[1] + (yy + 0.5) * RES
    occ = np.zeros((n, n), dtype=bool)
    for cx, cy, r in discs:
        occ[(x - cx) ** 2 + (y - cy) ** 2 <= r * r] = True
    return inflated_costmap(
        occ,
        RES,
        ORIGIN,
        inscribed_radius=INFLATION.inscribed_radius,
        inflation_radius=INFLATION.inflation_radius,
        cost_scaling_factor=INFLATION.cost_scaling_factor,
    )


def straight(length: float = 9.0) -> np.ndarray:
    return np.stack([np.linspace(0.0, length, 91), np.zeros(91)], axis=1)


def state(x: float = 0.0, y: float = 0.0, yaw: float = 0.0, v: float = 0.0, w: float = 0.0) -> RobotState:
    return RobotState(t=0.0, pose=Pose3D(x=x, y=y, yaw=yaw), v=v, omega=w)


def small(**kw: object) -> MPPIConfig:
    return MPPIConfig(**{"batch_size": 300, "time_steps": 40, **kw})


def drive(planner: MPPIPlanner, costmap: Costmap, path: np.ndarray, cycles: int, dt: float = 1 / 12):
    """Closed loop with perfect tracking; returns the poses (cycles + 1, 3) and the last plan."""
    st, poses, out = state(), [(0.0, 0.0, 0.0)], None
    for i in range(cycles):
        out = planner.step(st, path, costmap, t=i * dt)
        v, w = out.cmd.v, out.cmd.omega
        p = st.pose
        st = RobotState(
            t=(i + 1) * dt,
            pose=Pose3D(
                x=p.x + v * math.cos(p.yaw) * dt, y=p.y + v * math.sin(p.yaw) * dt, yaw=p.yaw + w * dt
            ),
            v=v,
            omega=w,
        )
        poses.append((st.pose.x, st.pose.y, st.pose.yaw))
        if GoalChecker(1.0).reached(st, tuple(path[-1])):  # the local planner stage's check before a cycle
            break
    return np.array(poses), out


def test_same_seed_same_command_bit_for_bit_and_reset_reseeds() -> None:
    cm, path = world((4.0, 0.5, 0.4)), straight()
    a, b = MPPIPlanner(small(seed=7), inflation=INFLATION), MPPIPlanner(small(seed=7), inflation=INFLATION)
    cmds_a = [a.step(state(v=0.5), path, cm, t=i * 0.1).cmd for i in range(3)]
    cmds_b = [b.step(state(v=0.5), path, cm, t=i * 0.1).cmd for i in range(3)]
    assert [(c.v, c.omega) for c in cmds_a] == [(c.v, c.omega) for c in cmds_b]
    a.reset()
    again = [a.step(state(v=0.5), path, cm, t=i * 0.1).cmd for i in range(3)]
    assert [(c.v, c.omega) for c in again] == [(c.v, c.omega) for c in cmds_a]
    other = MPPIPlanner(small(seed=8), inflation=INFLATION).step(state(v=0.5), path, cm, t=0.0).cmd
    assert (other.v, other.omega) != (cmds_a[0].v, cmds_a[0].omega)


def test_softmax_update_matches_brute_force() -> None:
    rng = np.random.default_rng(3)
    mean = rng.normal(size=(2, 2))
    samples = mean[None] + rng.normal(size=(3, 2, 2))
    costs = np.array([1.0, 1.4, 0.9])
    std, gamma, lam = np.array([0.2, 0.4]), 0.015, 0.3
    total = []
    for b in range(3):
        c = costs[b]
        for t in range(2):
            for ch in range(2):
                c += gamma / std[ch] ** 2 * mean[t, ch] * (samples[b, t, ch] - mean[t, ch])
        total.append(c)
    e = [math.exp(-(c - min(total)) / lam) for c in total]
    w = [x / sum(e) for x in e]
    expected = sum(w[b] * samples[b] for b in range(3))
    got, weights = weighted_update(mean, samples, costs, std=std, gamma=gamma, temperature=lam)
    np.testing.assert_allclose(weights, w, rtol=1e-12)
    np.testing.assert_allclose(got, expected, rtol=1e-12)


def test_every_rollout_keeps_the_kinematic_limits() -> None:
    lim = KinematicLimits(vx_max=1.5, vx_min=-0.5, wz_max=2.0, ax_max=4.0, ax_min=-3.0, az_max=1.5)
    rng = np.random.default_rng(0)
    raw_v, raw_w = rng.normal(0.0, 3.0, (500, 40)), rng.normal(0.0, 5.0, (500, 40))
    dt, v0, w0 = 0.05, 0.3, -0.2
    r = rollout(raw_v, raw_w, (1.0, 2.0, 0.5), v0, w0, lim, dt)
    assert r.v.min() >= lim.vx_min - 1e-12 and r.v.max() <= lim.vx_max + 1e-12
    assert np.abs(r.w).max() <= lim.wz_max + 1e-12
    v = np.hstack([np.full((500, 1), v0), r.v])
    w = np.hstack([np.full((500, 1), w0), r.w])
    dv, prev = np.diff(v, axis=1), v[:, :-1]
    away_from_zero = ((prev >= 0.0) & (dv > 0.0)) | ((prev < 0.0) & (dv < 0.0))
    limit = np.where(away_from_zero, lim.ax_max, -lim.ax_min) * dt
    assert np.all(np.abs(dv) <= limit + 1e-12)
    assert away_from_zero.any() and (~away_from_zero & (np.abs(dv) > lim.ax_max * dt * 0.5)).any()
    assert np.all(np.abs(np.diff(w, axis=1)) <= lim.az_max * dt + 1e-12)
    # the poses integrate the bounded velocities
    np.testing.assert_allclose(r.yaw[:, -1], 0.5 + r.w.sum(axis=1) * dt, atol=1e-9)
    step = np.hypot(np.diff(r.x, axis=1), np.diff(r.y, axis=1))
    np.testing.assert_allclose(step, np.abs(r.v[:, 1:]) * dt, atol=1e-9)


def _score(cm: Costmap, poses: np.ndarray, *, circles: np.ndarray | None = None, footprint: bool = True):
    fp = rectangle_footprint()
    return score_costmap(
        poses[..., 0],
        poses[..., 1],
        poses[..., 2],
        cm,
        footprint_outline(fp, 0.5 * cm.resolution),
        covering_circles(fp, INFLATION, cm.resolution) if circles is None else circles,
        circumscribed=circumscribed_cost(fp, INFLATION),
        consider_footprint=footprint,
        unknown_cost=0,
        critical_cost=300.0,
        collision_cost=1e6,
        near_goal=False,
        weight=3.81,
        power=1,
        point_step=1,
    )


def test_trajectory_through_a_lethal_cell_scores_the_collision_cost() -> None:
    cm = world((3.0, 0.0, 0.3))
    xs = np.linspace(0.5, 5.0, 20)
    through = np.stack([xs, np.zeros(20), np.zeros(20)], axis=1)
    beside = np.stack([xs, np.full(20, 3.0), np.zeros(20)], axis=1)
    s = _score(cm, np.stack([through, beside]))
    assert s.collides.tolist() == [True, False]
    assert s.cost[0] == pytest.approx(3.81 / 254 * 1e6 / 20)
    assert s.cost[1] < 1.0


def test_footprint_checked_only_where_the_centre_cost_reaches_the_circumscribed_cost() -> None:
    circ = circumscribed_cost(rectangle_footprint(), INFLATION)
    assert circ == math.floor(252 * math.exp(-3.0 * (math.hypot(0.95, 0.6) - 0.6)))
    data = np.zeros((40, 40), dtype=np.uint8)
    data[20 + 5, 20 + 9] = LETHAL  # under the front edge (x = 0.95 m) of a robot at the origin, cell (20, 20)
    pose = np.array([[[0.0, 0.0, 0.0]]])
    for centre, checked in ((circ - 1, False), (circ, True)):
        data[20, 20] = centre
        cm = Costmap(t=0.0, frame="odom", data=data.copy(), resolution=RES, origin=(-2.0, -2.0))
        s = _score(cm, pose, circles=np.zeros((0, 3)))
        assert s.footprint_checks == int(checked)
        assert bool(s.collides[0]) is checked
    # an inscribed centre: the footprint decides (no lethal cell under it: no collision, the critical cost)
    data[25, 29] = 0
    data[20, 20] = INSCRIBED
    cm = Costmap(t=0.0, frame="odom", data=data.copy(), resolution=RES, origin=(-2.0, -2.0))
    s = _score(cm, pose)
    assert not s.collides[0] and s.footprint_checks == 1
    assert s.cost[0] == pytest.approx(3.81 / 254 * 300.0)
    # the circular-robot model (no footprint): an inscribed centre is a collision
    assert _score(cm, pose, footprint=False).collides[0]


def test_covering_circles_skip_only_footprints_that_are_free() -> None:
    cm = world((3.0, 0.0, 0.3), (1.0, 2.5, 0.5))
    rng = np.random.default_rng(1)
    poses = np.stack(
        [rng.uniform(0.0, 5.0, (400, 1)), rng.uniform(-1.5, 3.5, (400, 1)), rng.uniform(-3, 3, (400, 1))],
        axis=2,
    )
    fast, plain = _score(cm, poses), _score(cm, poses, circles=np.zeros((0, 3)))
    np.testing.assert_array_equal(fast.collides, plain.collides)
    assert 20 < fast.collides.sum() < 380


def test_free_corridor_drives_forward_along_the_path() -> None:
    cm, path = world((5.0, 3.0, 0.5), (5.0, -3.0, 0.5)), straight()
    poses, out = drive(MPPIPlanner(MPPIConfig(batch_size=1000), inflation=INFLATION), cm, path, 30)
    assert out.status == "ok"
    assert poses[-1, 0] > 1.0 and abs(poses[-1, 1]) < 0.2 and abs(poses[-1, 2]) < 0.2
    assert out.cmd.v > 0.5
    assert out.trajectory.shape == (57, 3) and out.trajectory[-1, 0] > out.trajectory[0, 0] + 1.0


def test_obstacle_ahead_is_driven_around() -> None:
    cm, path = world((4.0, 0.4, 0.5)), straight()
    # an agile robot (2 rad/s, 4 m/s^2): with 1 rad/s the samples find no way round in time and it stops.
    # The path runs through the obstacle (no global planner here), so the swerve is tight: half a cell of
    # padding, since a whole one tips it into stopping in front (safe, but not what this test is about)
    agile = MPPIConfig(batch_size=1000, wz_max=2.0, ax_max=4.0, ax_min=-4.0, az_max=1.5, cell_padding=0.5)
    poses, out = drive(MPPIPlanner(agile, inflation=INFLATION), cm, path, 140)
    samples = RobotModel().footprint_samples(RES)
    assert not footprint_collides(cm, poses, samples).any()
    assert GoalChecker(1.0).reached(state(*poses[-1]), tuple(path[-1]))
    near = np.abs(poses[:, 0] - 4.0) < 0.5
    assert near.any() and np.min(poses[near, 1]) < -0.5  # passed on the free side


@pytest.mark.parametrize(
    ("costmap", "st", "path", "reason"),
    [
        (Costmap(0.0, "odom", np.zeros((0, 0), np.uint8), RES, ORIGIN), state(), straight(), "no_costmap"),
        (None, state(), straight(), "no_costmap"),
        (world(), state(x=math.nan), straight(), "invalid_state"),
        (world(), state(), np.full((5, 2), math.nan), "goal_unreachable"),
        (world(), state(), np.zeros((0, 2)), "goal_unreachable"),
    ],
)
def test_bad_input_fails_clearly_with_a_zero_command(costmap, st, path, reason) -> None:
    out = MPPIPlanner(small(), inflation=INFLATION).step(st, path, costmap, t=0.0)
    assert (out.status, out.reason, out.cmd.v, out.cmd.omega) == ("failed", reason, 0.0, 0.0)


def test_nan_costmap_cells_are_unknown_not_nan() -> None:
    data = world().data.astype(float)
    data[:, 120:] = math.nan
    cm = Costmap(0.0, "odom", data, RES, ORIGIN)
    out = MPPIPlanner(small(), inflation=INFLATION).step(state(), straight(), cm, t=0.0)
    assert out.status == "ok" and math.isfinite(out.cmd.v) and math.isfinite(out.cmd.omega)
    assert np.isfinite(out.trajectory).all()
    blocked = MPPIPlanner(small(unknown_cost=LETHAL), inflation=INFLATION)
    cm = Costmap(0.0, "odom", np.full((200, 200), math.nan), RES, ORIGIN)
    out = blocked.step(state(), straight(), cm, t=0.0)
    assert (out.status, out.reason, out.cmd.v) == ("failed", "no_feasible_trajectory", 0.0)


def test_lethal_cells_under_the_robot_are_cleared_cells_ahead_are_not() -> None:
    # a phantom under the robot's centre (one at its edge is guarded, see the escape guard's tests)
    cm = world((0.0, 0.0, 0.25))
    planner = MPPIPlanner(small(), inflation=INFLATION)
    out = planner.step(state(), straight(), cm, t=0.0)
    assert out.status == "ok" and out.cmd.v > 0.0
    kept = MPPIPlanner(small(clear_footprint=False), inflation=INFLATION).step(state(), straight(), cm, t=0.0)
    assert (kept.status, kept.reason) == ("failed", "no_feasible_trajectory")
    # a cell not under the footprint yet still counts: the path ahead is walled off
    wall = world((0.0, 0.0, 0.25), (2.5, 0.0, 1.2))
    ahead = MPPIPlanner(small(vx_min=0.0), inflation=INFLATION).step(state(), straight(), wall, t=0.0)
    assert ahead.trajectory[-1, 0] < 1.5 - 0.95


def test_raw_costmap_without_inflation_still_checks_the_footprint() -> None:
    n = int(20 / RES)
    yy, xx = np.mgrid[0:n, 0:n]
    x, y = ORIGIN[0] + (xx + 0.5) * RES, ORIGIN[1] + (yy + 0.5) * RES
    data = np.zeros((n, n), dtype=np.uint8)
    data[(x > 3.0) & (x < 5.0) & (y > 0.4) & (y < 0.7)] = LETHAL  # beside the centre line, in the footprint
    cm = Costmap(0.0, "odom", data, RES, ORIGIN)
    poses, _ = drive(MPPIPlanner(MPPIConfig(batch_size=1000), inflation=INFLATION), cm, straight(), 100)
    assert not footprint_collides(cm, poses, RobotModel().footprint_samples(RES / 2)).any()
    assert poses[-1, 0] > 5.0


def test_a_coarse_lethal_cell_keeps_the_footprint_a_cell_away() -> None:
    # 0.5 m cells: the lethal column starts 0.05 m beyond the footprint's front, and the obstacle it marks
    # may reach into the free cell before it, so the pose counts as a collision (the default half cell)
    res, n = 0.5, 40
    occ = np.zeros((n, n), dtype=bool)
    occ[:, int((1.0 - ORIGIN[0]) / res)] = True  # cells x in [1.0, 1.5)
    cm = inflated_costmap(
        occ,
        res,
        (-10.0, -10.0),
        inscribed_radius=INFLATION.inscribed_radius,
        inflation_radius=INFLATION.inflation_radius,
        cost_scaling_factor=INFLATION.cost_scaling_factor,
    )
    zero = np.zeros((1, 2))
    r = Rollouts(zero, zero.copy(), zero.copy(), zero.copy(), zero.copy(), zero.copy(), zero.copy())
    for cells, collides in ((0.5, True), (0.0, False)):
        planner = MPPIPlanner(small(cell_padding=cells), inflation=INFLATION)
        ctx = path_context(straight(), np.zeros(3), cm, planner.config)
        assert bool(planner._score(r, ctx, cm).collides[0]) is collides
    # the default whole cell: 0.3 m back still collides, a pose more than a cell away is free
    default = MPPIPlanner(small(), inflation=INFLATION)
    ctx = path_context(straight(), np.zeros(3), cm, default.config)
    for back, collides in ((0.3, True), (0.55, False)):
        pose = zero - back
        r = Rollouts(pose, zero.copy(), zero.copy(), zero.copy(), zero.copy(), zero.copy(), zero.copy())
        assert bool(default._score(r, ctx, cm).collides[0]) is collides


def test_the_escape_guard_blocks_trajectories_that_take_a_cleared_cell_deeper() -> None:
    from stack.planning.mppi.escape import goes_deeper, overlap_at

    fp = rectangle_footprint(0.95, 0.6)
    n = int(20 / RES)
    data = np.zeros((n, n), dtype=np.uint8)
    data[100, 109] = LETHAL  # the cell centred (0.95, 0.05): inside the front edge, 0.05 m deep at yaw 0
    cm = Costmap(0.0, "odom", data, RES, ORIGIN)
    ov = overlap_at(cm, np.zeros(3), fp, band=0.15)
    assert ov is not None and len(ov.cells) == 1 and ov.depth[0] == pytest.approx(0.0, abs=1e-9)
    ramp = np.linspace(0.0, 0.5, 6)[None, :]
    zeros = np.zeros_like(ramp)
    paths = {  # x, y, yaw (1, 6)
        "forward": (ramp, zeros, zeros),
        "backward": (-ramp, zeros, zeros),
        "sideways": (zeros, ramp, zeros),
        "turning": (zeros, zeros, ramp),  # the front edge's outer half swings into the cell
    }
    out = {k: bool(goes_deeper(ov, *xyz, point_step=1, tolerance=1e-3)[0]) for k, xyz in paths.items()}
    assert out == {"forward": True, "backward": False, "sideways": False, "turning": True}
    # nothing under the footprint: no overlap to guard
    assert (
        overlap_at(Costmap(0.0, "odom", np.zeros((n, n), np.uint8), RES, ORIGIN), np.zeros(3), fp, 0.15)
        is None
    )
    # a cell deep under the robot is an artefact the robot may turn over: not guarded
    data[:] = 0
    data[100, 100] = LETHAL
    assert overlap_at(cm, np.zeros(3), fp, band=0.15) is None


def test_a_robot_overlapping_a_small_obstacle_does_not_creep_over_it() -> None:
    # an obstacle at the footprint's front-left corner, reaching 0.05 m past the padded front edge and
    # 0.2 m past its left side, the path straight ahead: with clearing alone the robot drives on, and the
    # obstacle slides 0.15 m deep along its side (nothing ahead is lethal once the cells are cleared)
    n = int(20 / RES)
    data = np.zeros((n, n), dtype=np.uint8)
    data[104:106, 109] = LETHAL  # x in [0.9, 1.0), y in [0.4, 0.6)
    cm = Costmap(0.0, "odom", data, RES, ORIGIN)
    cells = np.array([[0.95, 0.45], [0.95, 0.55]])

    def deepest(poses: np.ndarray) -> float:
        """The cells' greatest depth in the bare footprint over the drive (m; < 0: outside)."""
        d = []
        for x, y, yaw in poses:
            c, s = math.cos(yaw), math.sin(yaw)
            lx = c * (cells[:, 0] - x) + s * (cells[:, 1] - y)
            ly = -s * (cells[:, 0] - x) + c * (cells[:, 1] - y)
            d.append(np.minimum(0.95 - np.abs(lx), 0.6 - np.abs(ly)).max())
        return max(d)

    start = deepest(np.zeros((1, 3)))
    creeping, _ = drive(MPPIPlanner(small(escape_guard=False), inflation=None), cm, straight(), 60)
    guarded, _ = drive(MPPIPlanner(small(), inflation=None), cm, straight(), 60)
    assert deepest(creeping) > start + 0.1  # the failure the guard prevents
    assert deepest(guarded) <= start + 0.02


def test_a_passage_only_the_bare_footprint_fits_is_driven_after_a_stall() -> None:
    # walls 1.6 m apart for x in [2, 6]: the 1.2 m-wide footprint fits, padded by 3 cells (0.3 m a side)
    # it does not
    n = int(20 / RES)
    yy, xx = np.mgrid[0:n, 0:n]
    x, y = ORIGIN[0] + (xx + 0.5) * RES, ORIGIN[1] + (yy + 0.5) * RES
    data = np.zeros((n, n), dtype=np.uint8)
    data[(x > 2.0) & (x < 6.0) & (np.abs(y) > 0.8)] = LETHAL
    cm = Costmap(0.0, "odom", data, RES, ORIGIN)
    cfg = {"batch_size": 400, "cell_padding": 3.0}
    planner = MPPIPlanner(MPPIConfig(**cfg), inflation=None)
    poses, _ = drive(planner, cm, straight(), 300)
    assert poses[-1, 0] > 6.5 and planner.fallback_cycles > 0
    assert not footprint_collides(cm, poses, RobotModel().footprint_samples(RES / 2)).any()
    held, _ = drive(
        MPPIPlanner(MPPIConfig(**cfg, clearance_fallback=False, clearance_stall_cycles=None), inflation=None),
        cm,
        straight(),
        150,
    )
    assert held[:, 0].max() < 2.0


def test_the_bare_footprint_fallback_waits_until_the_robot_is_slow() -> None:
    # inside a passage 1.6 m wide that the footprint padded by 3 cells (0.3 m a side) does not fit: no
    # sample is free with the padding; at a walking pace the cycle is planned on the bare footprint, at
    # speed it fails (a zero command: the robot brakes before it may come closer)
    n = int(20 / RES)
    yy, xx = np.mgrid[0:n, 0:n]
    x, y = ORIGIN[0] + (xx + 0.5) * RES, ORIGIN[1] + (yy + 0.5) * RES
    data = np.zeros((n, n), dtype=np.uint8)
    data[(x > -2.0) & (x < 6.0) & (np.abs(y) > 0.8)] = LETHAL
    cm = Costmap(0.0, "odom", data, RES, ORIGIN)
    out = {}
    for v in (0.2, 1.0):
        planner = MPPIPlanner(MPPIConfig(batch_size=400, cell_padding=3.0), inflation=None)
        plan = planner.step(state(v=v), straight(), cm, t=0.0)
        out[v] = (plan.status, planner.fallback_cycles, plan.cmd.v)
    assert out[0.2][:2] == ("ok", 1) and out[0.2][2] > 0.0
    assert out[1.0] == ("failed", 0, 0.0)
