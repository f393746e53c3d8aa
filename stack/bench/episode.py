"""One benchmark run in the stepped runner (simulated time): build the stack, drive to the goal, score it.

The run ends on the first of: the goal reached (``planning.local.xy_goal_tolerance`` met, by the goal
checker the mission manager and the local planner share; the run then waits up to ``settle_s`` for the
robot to stop), a collision (with the obstacle's id), a planner abort (too many failed replans or blocked
bands, with the reason) or the timeout (3 x l* / 1 m/s + 30 s). Success is the paper's: final position
within 2 m of the goal and no collision. The run is scored on the simulator's true pose (``truth_state``);
with ``localization.kind: ekf`` the mission manager judges the goal on the map-frame estimate, so a run can
end ``goal_reached`` with the true pose farther than the goal tolerance, and the record carries the
estimate's RMS error (``ekf_rms_m``). Each run's seed drives the simulator's sensor noise, the mono
stand-in's drift and the start jitter.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from stack.bench.crowns import CrownContacts, LowCrowns
from stack.bench.map_quality import MapQuality
from stack.bench.metrics import distance_ratio, is_success, spl_term
from stack.bench.oracle import OracleConfig, OraclePath, oracle_path
from stack.bench.protocol import EpisodeSpec, Protocol, stack_config, start_jitter
from stack.bench.results import EpisodeResult
from stack.bench.signals import EpisodeSignals, stationary_times
from stack.core.geometry import polyline_length
from stack.runtime.observer import RunnerObserver
from stack.worlds import World, load_world
from stack.worlds.schema import StartPose

log = logging.getLogger(__name__)

GOAL_ID = "bench"


@dataclass(frozen=True)
class EpisodeHooks:
    """Test and profiling hooks: ``sim_config`` for the simulator (default: one ray-casting thread),
    ``ground_filter`` replacing CSF, ``params`` (dotted keys) applied on top of the configuration,
    ``on_runner`` called with the runner before it starts, ``record_dir`` a folder receiving one MCAP
    recording per episode (:func:`stack.recording.observer.episode_recording`)."""

    sim_config: Any = None
    ground_filter: Any = None
    params: dict[str, Any] | None = None
    on_runner: Callable[[Any], None] | None = None
    record_dir: Any = None


def jittered_world(world: World, seed: int, protocol: Protocol) -> tuple[World, tuple[float, float, float]]:
    """A copy of ``world`` whose start pose carries the run's jitter; returns it and the start (x, y, yaw)."""
    dx, dy, dyaw = start_jitter(seed, protocol)
    s = world.spec.start
    start = StartPose(x=s.x + dx, y=s.y + dy, yaw=s.yaw + dyaw)
    spec = world.spec.model_copy(update={"start": start})
    return World(spec=spec, path=world.path, heights=world.heights), (start.x, start.y, start.yaw)


class _EstimateError(RunnerObserver):
    """Horizontal error of each published map-frame estimate against the true pose at that time."""

    def __init__(self, bus: Any) -> None:
        self.bus = bus
        self.sq: list[float] = []

    def on_publish(self, topic: str, value: Any, t: float) -> None:
        truth = self.bus.latest("truth_state") if topic == "map_state" else None
        if truth is not None:
            self.sq.append((value.pose.x - truth.pose.x) ** 2 + (value.pose.y - truth.pose.y) ** 2)

    def rms(self) -> float | None:
        return round(float(np.sqrt(np.mean(self.sq))), 4) if self.sq else None


class _StepCPU(RunnerObserver):
    """The CPU seconds of each stage's steps (their thread's, so other processes' load does not count):
    where an episode's time goes."""

    def __init__(self, stages: list[Any]) -> None:
        self.busy = {s.name: 0.0 for s in stages}

    def on_step(self, stage: str, t: float, outputs: dict[str, Any], cpu_s: float) -> None:
        self.busy[stage] += cpu_s


def _default_sim_config() -> Any:
    from stack.sim import SimConfig

    return SimConfig(threads=1)


def _build_runner(
    spec: EpisodeSpec, cfg: Any, run_world: World, *, protocol: Protocol, hooks: EpisodeHooks, timeout: float
) -> tuple[Any, _StepCPU, _EstimateError, EpisodeSignals, MapQuality]:
    """The stepped runner of an episode's stack, with the episode's parameters and hooks applied, the
    observer that sums each stage's CPU time, the one that measures the estimate's error, the one that
    collects the signals explaining a failure and the one that measures the local costmap against the
    world."""
    from stack.config import apply_params
    from stack.runtime import SteppedRunner, build_stages

    params = {
        "safety.goal_timeout_s": min(timeout + 60.0, 36000.0),
        # TEB stops optimising at a wall-clock budget: in simulated time that would make the outcome depend
        # on this machine's speed and load. Its iteration counts bound the work; the runner's planning
        # latency models the robot's compute time.
        "planning.teb.max_planning_time": None,
        **(hooks.params or {}),
    }
    cfg = apply_params(cfg, params)
    sim_config = hooks.sim_config if hooks.sim_config is not None else _default_sim_config()
    stages = build_stages(cfg, world=run_world, seed=spec.seed, sim_config=sim_config)
    if hooks.ground_filter is not None:
        for s in stages:
            if s.name == "mapping":
                s.ground_filter = hooks.ground_filter
    cpu = _StepCPU(stages)
    runner = SteppedRunner(stages, cfg, record_dt=protocol.record_dt)
    runner.add_observer(cpu)
    est_error = _EstimateError(runner.bus)
    runner.add_observer(est_error)
    signals = EpisodeSignals(runner.bus, cfg.robot.footprint_samples(0.1), cfg.robot.circumscribed_radius)
    runner.add_observer(signals)
    map_quality = MapQuality(
        run_world,
        sensor="lidar" if cfg.perception.mode == "lidar" else "camera",
        lethal_height=cfg.mapping.costmap.thresholds[-1],
        max_depth=cfg.perception.mono.max_depth,
    )
    runner.add_observer(map_quality)
    if hooks.on_runner is not None:
        hooks.on_runner(runner)
    return runner, cpu, est_error, signals, map_quality


def _drive(runner: Any, protocol: Protocol, timeout: float) -> tuple[Any, str, str, str | None]:
    """Run until a collision, the goal's end or ``timeout``; after a goal reached, let the robot come to
    rest. Returns (the runner's result, outcome, reason, obstacle id)."""

    def ended(r: Any) -> bool:
        if r.bus.latest("collision") is not None:
            return True
        goal = r.bus.latest("goal")
        return goal is not None and goal.id == GOAL_ID and goal.state != "active"

    result = runner.run_until(ended, t_max=timeout)
    collision = runner.bus.latest("collision")
    goal = runner.bus.latest("goal")
    obstacle_id = None
    if collision is not None:
        outcome, obstacle_id = "collision", str(getattr(collision, "obstacle_id", collision))
        reason = f"collision with {obstacle_id}"
    elif goal is not None and goal.id == GOAL_ID and goal.state == "succeeded":
        outcome, reason = "goal_reached", ""
        # the command gate now holds zero velocity: let the robot come to rest (or collide while braking)

        def stopped(r: Any) -> bool:
            state = r.bus.latest("truth_state")
            return r.bus.latest("collision") is not None or (
                state is not None and abs(state.v) < protocol.stop_speed
            )

        runner.run_for(protocol.settle_s, stopped)
        collision = runner.bus.latest("collision")
        if collision is not None:
            outcome, obstacle_id = "collision", str(getattr(collision, "obstacle_id", collision))
            reason = f"collision with {obstacle_id} while stopping"
    elif goal is not None and goal.id == GOAL_ID and goal.state in ("aborted", "canceled"):
        outcome, reason = "abort", goal.reason or goal.state
    else:
        outcome, reason = "timeout", f"no goal after {timeout:.0f} s"
    return result, outcome, reason, obstacle_id


def _driven(runner: Any, start: tuple) -> tuple[np.ndarray, tuple[float, float], np.ndarray]:
    """(recorded trajectory [[t, x, y], ...], final position, driven (N, 2) polyline ending at the final
    position) of the whole run, settling included."""
    traj = runner.trajectory()
    state = runner.bus.latest("truth_state")  # scored on the true pose, whatever the robot believes
    final = (float(state.pose.x), float(state.pose.y)) if state is not None else start[:2]
    xy = traj[:, 1:3] if len(traj) else np.array([start[:2]])
    if len(traj) == 0 or np.hypot(*(xy[-1] - np.asarray(final))) > 1e-9:
        xy = np.vstack([xy, final])
    return traj, final, xy


def run_episode(
    spec: EpisodeSpec,
    *,
    protocol: Protocol | None = None,
    world: World | None = None,
    reference: OraclePath | None = None,
    oracle_config: OracleConfig | None = None,
    hooks: EpisodeHooks | None = None,
) -> EpisodeResult:
    """Run one episode (see the module docstring). ``world``/``reference``: pre-loaded to save time."""
    from stack.runtime import SetGoal

    protocol = protocol or Protocol()
    hooks = hooks or EpisodeHooks()
    w0, c0 = time.perf_counter(), time.process_time()
    base = world if world is not None else load_world(spec.world)
    goal_xy = _goal_of(base, spec.goal)
    cfg = stack_config(spec.config, base.name, edge_mask=spec.edge_mask, smoothing=spec.smoothing)
    ref = reference or oracle_path(base, goal_xy, config=oracle_config, robot=cfg.robot)
    timeout = protocol.timeout_s(ref.length)
    run_world, start = jittered_world(base, spec.seed, protocol)

    runner, cpu, est_error, signals, map_quality = _build_runner(
        spec, cfg, run_world, protocol=protocol, hooks=hooks, timeout=timeout
    )
    crowns = CrownContacts(LowCrowns.of(run_world, cfg.robot.body_height), cfg.robot)
    runner.add_observer(crowns)
    recording = None
    if hooks.record_dir is not None:
        from stack.recording.observer import episode_recording

        recording = episode_recording(hooks.record_dir, spec, runner)
    # the world file's frame is the map frame: with the EKF the goal follows the GNSS-corrected estimate
    runner.submit("mission", SetGoal(GOAL_ID, goal_xy[0], goal_xy[1], frame="map"))
    w_setup = time.perf_counter() - w0
    result, outcome, reason, obstacle_id = _drive(runner, protocol, timeout)
    if recording is not None:
        recording.close()
    traj, final, xy = _driven(runner, start)
    stationary_s, stationary_end_s = stationary_times(traj, protocol.stop_speed)
    driven = polyline_length(xy)
    success = outcome != "collision" and is_success(final, goal_xy, protocol.success_radius)
    errors = [f"{t:.2f}s {stage}: {msg}" for t, stage, msg in result.errors]
    wall_total = time.perf_counter() - w0
    cpu_total = time.process_time() - c0
    return EpisodeResult(
        config=spec.config,
        label=spec.label,
        world=spec.world,
        goal=spec.goal,
        run=spec.run,
        seed=spec.seed,
        goal_xy=goal_xy,
        start=tuple(round(v, 6) for v in start),
        outcome=outcome,
        success=bool(success),
        reason=reason,
        obstacle_id=obstacle_id,
        path_length=round(driven, 4),
        reference_length=round(ref.length, 4),
        final_xy=(round(final[0], 4), round(final[1], 4)),
        final_distance=round(float(np.hypot(final[0] - goal_xy[0], final[1] - goal_xy[1])), 4),
        t_end=round(runner.t, 4),
        timeout_s=round(timeout, 3),
        spl=round(spl_term(success, ref.length, driven), 6),
        spl_standard=round(spl_term(success, ref.length, driven, clip=True), 6),
        dr=round(distance_ratio(success, ref.points, xy, delta=protocol.dr_delta), 6),
        edge_mask=spec.edge_mask,
        smoothing=spec.smoothing,
        ekf_rms_m=est_error.rms(),
        **signals.record(runner.t),
        map_quality=map_quality.record(),
        **crowns.record(),
        stationary_s=stationary_s,
        stationary_end_s=stationary_end_s,
        stage_errors=errors[:20],
        trajectory=[[round(r[0], 3), round(r[1], 3), round(r[2], 3)] for r in traj],
        wall=_cost_record(w_setup, wall_total, cpu_total, runner.t, cpu.busy),
    )


def _goal_of(world: World, goal: str) -> tuple[float, float]:
    """The (x, y) of ``world``'s goal named ``goal``; ``ValueError`` naming the goals it has."""
    if goal not in world.spec.goals:
        raise ValueError(f"world {world.name!r} has no goal {goal!r} (goals: {list(world.spec.goals)})")
    g = world.spec.goals[goal]
    return float(g.x), float(g.y)


def _cost_record(
    setup_s: float, wall_s: float, cpu_s: float, sim_t: float, busy: dict[str, float]
) -> dict[str, float]:
    """The episode's ``wall`` record: setup, wall and process CPU seconds, simulated seconds per wall second
    and each stage's busy CPU seconds."""
    return {
        "setup_s": round(setup_s, 3),
        "total_s": round(wall_s, 3),
        "cpu_s": round(cpu_s, 3),
        "sim_per_wall": round(sim_t / max(wall_s, 1e-9), 3),
        **{f"{name}_s": round(v, 3) for name, v in busy.items()},
    }
