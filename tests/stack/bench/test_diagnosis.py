"""Failure causes in user terms, one test per cause on synthetic episode records, and the signals they are
derived from (lethal fractions, standing time, the bus observer)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from stack.bench import EpisodeResult, diagnose
from stack.bench.diagnosis import ADVICE, STUCK_S
from stack.bench.signals import EpisodeSignals, footprint_lethal_fraction, lethal_fraction, stationary_times
from stack.core import LETHAL, UNKNOWN, Costmap, Pose3D, RobotModel, RobotState, VelocityCommand

MODEL = RobotModel()


def _moving(t_end: float, *, stop_at: float | None = None) -> list[list[float]]:
    """[t, x, y] every 0.1 s at 1 m/s along x, standing still from ``stop_at`` s on."""
    out, x = [], 0.0
    for k in range(int(round(t_end / 0.1)) + 1):
        t = round(k * 0.1, 3)
        if k and (stop_at is None or t <= stop_at):
            x += 0.1
        out.append([t, round(x, 3), 0.0])
    return out


def _failed(outcome: str = "abort", reason: str = "too many recoveries (6)", **kw) -> EpisodeResult:
    """A failed run with healthy signals (a clear map, a path all along, no failed cycles), moving."""
    t_end = kw.pop("t_end", 60.0)
    fields = dict(
        start_footprint_lethal=0.0,
        start_surround_lethal=0.05,
        footprint_lethal_max=0.0,
        local_lethal_median=0.1,
        no_path_s=0.0,
        local_failures={},
        stationary_s=0.0,
        stationary_end_s=0.0,
        trajectory=_moving(t_end),
    )
    fields.update(kw)
    return EpisodeResult(
        config="lidar-real-params",
        label="lidar-real-params",
        world="w",
        goal="20m",
        run=0,
        seed=1,
        goal_xy=(20.0, 0.0),
        start=(0.0, 0.0, 0.0),
        outcome=outcome,  # type: ignore[arg-type]
        success=False,
        reason=reason,
        obstacle_id="tree_3" if outcome == "collision" else None,
        path_length=15.0,
        reference_length=20.0,
        final_xy=(15.0, 0.0),
        final_distance=5.0,
        t_end=t_end,
        timeout_s=90.0,
        spl=0.0,
        spl_standard=0.0,
        dr=0.7,
        **fields,
    )


def test_a_success_has_no_cause_and_a_collision_is_a_collision() -> None:
    ok = _failed(outcome="goal_reached", reason="")
    assert diagnose(EpisodeResult(**{**ok.__dict__, "success": True})).cause == ""
    d = diagnose(_failed("collision", "collision with tree_3", start_footprint_lethal=0.9))
    assert d.cause == "collision" and d.detail == "collision with tree_3"  # a collision beats every signal


@pytest.mark.parametrize(
    "signal",
    [
        {"start_footprint_lethal": 0.35},  # lethal cells under the robot's own footprint at the start
        {"start_surround_lethal": 0.8},  # and around it
        {"footprint_lethal_max": 0.6},  # standing on "obstacle" later
        {"local_lethal_median": 0.9},  # the whole local map lethal
    ],
)
def test_the_ground_filter_is_blamed_for_lethal_ground_under_and_around_the_robot(signal: dict) -> None:
    d = diagnose(_failed(no_path_s=50.0, **signal))  # no path either, but the map is why
    assert d.cause == "ground_filter_unsuited" and "%" in d.detail
    assert "ground.csf" in d.advice
    assert diagnose(_failed(start_footprint_lethal=0.1, local_lethal_median=0.3)).cause != d.cause


def test_a_lidar_map_lethal_on_bare_terrain_blames_the_ground_filter_a_camera_map_does_not() -> None:
    quality = {"false_lethal_frac": 0.35, "missed_obstacle_frac": 0.0}
    d = diagnose(_failed(no_path_s=50.0, map_quality=quality))
    assert d.cause == "ground_filter_unsuited" and "35% of the map's lethal cells" in d.detail
    assert diagnose(_failed(no_path_s=50.0, map_quality={**quality, "false_lethal_frac": 0.05})).cause == (
        "no_path_at_clearance"
    )
    mono = _failed(no_path_s=50.0, map_quality=quality)
    mono = EpisodeResult(**{**mono.__dict__, "config": "mono-stcd", "label": "mono-stcd"})
    assert diagnose(mono).cause == "no_path_at_clearance"  # depth error, not the cloth


def test_no_path_at_the_required_clearance() -> None:
    d = diagnose(_failed(reason="unreachable: A* found no path for 30.0 s", no_path_s=35.0))
    assert d.cause == "no_path_at_clearance" and "35 of 60 s" in d.detail
    assert diagnose(_failed(no_path_s=5.0)).cause != "no_path_at_clearance"  # a short gap in the plan


def test_oscillating() -> None:
    d = diagnose(_failed(local_failures={"oscillating": 18, "no_feasible_trajectory": 3}))
    assert d.cause == "oscillating" and d.detail == "18 oscillating cycles"
    # a handful of oscillating cycles in a run that mostly stood with the planner 'ok': stuck, not oscillating
    few = _failed("timeout", "", t_end=167.0, local_failures={"oscillating": 4}, stationary_s=95.0)
    assert diagnose(few).cause == "timeout_stuck"


def test_boxed_in_needs_infeasible_cycles_and_a_standing_robot() -> None:
    fails = {"no_feasible_trajectory": 40, "oscillating": 2}
    d = diagnose(_failed(local_failures=fails, stationary_end_s=6.0))
    assert d.cause == "boxed_in" and "manoeuvre" in d.advice
    assert diagnose(_failed(local_failures=fails, stationary_end_s=0.5)).cause == "other"  # still moving
    # a record without the standing time: it is read from the trajectory (standing the last 8 s)
    old = _failed(local_failures=fails, stationary_end_s=None, trajectory=_moving(60.0, stop_at=52.0))
    assert diagnose(old).cause == "boxed_in"


def test_timeout_while_stuck_and_while_moving() -> None:
    stuck = diagnose(_failed("timeout", "no goal after 90 s", t_end=90.0, stationary_end_s=STUCK_S + 5))
    assert stuck.cause == "timeout_stuck" and "15 s" in stuck.detail
    inching = diagnose(_failed("timeout", "", t_end=90.0, stationary_s=60.0, stationary_end_s=1.0))
    assert inching.cause == "timeout_stuck" and "standing 60 of 90 s" in inching.detail
    moving = diagnose(_failed("timeout", "no goal after 90 s", t_end=90.0, stationary_end_s=1.0))
    assert moving.cause == "timeout_moving" and "15 m against a reference of 20 m" in moving.detail


def test_an_abort_without_telling_signals_keeps_its_reason_and_every_cause_has_advice() -> None:
    d = diagnose(_failed(reason="local planner gave up"))
    assert d.cause == "other" and d.detail == "local planner gave up"
    assert all(ADVICE[c] for c in ADVICE if c not in ("", "other"))


def _grid(lethal_box: tuple[float, float, float, float] | None = None, unknown_left: bool = False) -> Costmap:
    """10 m x 10 m at 0.1 m centred on the origin."""
    n = 100
    data = np.zeros((n, n), dtype=np.uint8)
    yy, xx = np.mgrid[0:n, 0:n]
    x, y = -5.0 + (xx + 0.5) * 0.1, -5.0 + (yy + 0.5) * 0.1
    if lethal_box is not None:
        x0, x1, y0, y1 = lethal_box
        data[(x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)] = LETHAL
    if unknown_left:
        data[x < 0.0] = UNKNOWN
    return Costmap(t=0.0, frame="odom", data=data, resolution=0.1, origin=(-5.0, -5.0))


def test_lethal_fractions_under_the_footprint_and_of_the_known_map() -> None:
    samples = MODEL.footprint_samples(0.1)
    front = _grid((0.0, 2.0, -2.0, 2.0))  # lethal from x = 0 on: the front half of the footprint
    assert footprint_lethal_fraction(front, (0.0, 0.0, 0.0), samples) == pytest.approx(0.5, abs=0.06)
    assert footprint_lethal_fraction(front, (0.0, 0.0, np.pi), samples) == pytest.approx(0.5, abs=0.06)
    assert footprint_lethal_fraction(front, (-3.0, 0.0, 0.0), samples) == 0.0
    half = _grid((0.0, 5.0, -5.0, 5.0), unknown_left=True)  # the known half all lethal
    assert lethal_fraction(half) == 1.0 and lethal_fraction(_grid()) == 0.0
    assert lethal_fraction(front, (3.0, 0.0), 0.5) == 0.0 and lethal_fraction(front, (1.0, 0.0), 0.5) == 1.0


def test_standing_time_in_all_and_at_the_end() -> None:
    total, end = stationary_times(np.asarray(_moving(20.0, stop_at=12.0)), 0.05)
    assert total == pytest.approx(8.0, abs=0.11) and end == pytest.approx(8.0, abs=0.11)
    assert stationary_times(np.asarray(_moving(20.0)), 0.05) == (0.0, 0.0)


def test_the_observer_collects_the_signals_from_the_bus() -> None:
    state = RobotState(t=0.0, pose=Pose3D(x=0.0, y=0.0, yaw=0.0))
    bus = SimpleNamespace(latest=lambda topic: state if topic == "truth_state" else None)
    sig = EpisodeSignals(bus, MODEL.footprint_samples(0.1), MODEL.circumscribed_radius)
    sig.on_publish("map", SimpleNamespace(local=_grid((-5.0, 5.0, -5.0, 5.0))), 0.0)  # all lethal at start
    sig.on_publish("map", SimpleNamespace(local=_grid()), 1.0)
    sig.on_publish("global_plan", SimpleNamespace(status="no_path"), 2.0)
    sig.on_publish("global_plan", SimpleNamespace(status="ok"), 5.0)
    sig.on_publish("global_plan", SimpleNamespace(status="no_path"), 8.0)

    def plan(status: str, reason: str, cmd_reason: str = "") -> SimpleNamespace:
        cmd = VelocityCommand(0.0, 0.0, 0.0, cmd_reason)
        return SimpleNamespace(plan=SimpleNamespace(status=status, reason=reason, cmd=cmd))

    for p in (
        plan("failed", "oscillating"),
        plan("recovering", "oscillating", "manoeuvre_rotate"),
        plan("recovering", "oscillating", "manoeuvre_rotate"),
        plan("ok", ""),
        plan("recovering", "stalled", "manoeuvre_reverse"),
    ):
        sig.on_publish("local_plan", p, 3.0)
    rec = sig.record(10.0)
    assert rec["start_footprint_lethal"] == 1.0 and rec["start_surround_lethal"] == 1.0
    assert rec["footprint_lethal_max"] == 1.0 and rec["local_lethal_median"] == 0.5
    assert rec["no_path_s"] == pytest.approx(5.0)  # 2-5 s and 8-10 s (the run's end)
    assert rec["local_failures"] == {"oscillating": 3, "stalled": 1} and rec["manoeuvres"] == 2
