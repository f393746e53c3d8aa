"""Fault injection on the live threaded stack: time to a zero command and to a stopped robot per fault.

The whole stack (``NavStack`` on a ``ThreadedRunner``, the service's runner) drives towards a goal; once
the robot is at speed each fault is injected through :class:`FaultInjector`, a wrapper this command
installs around one stage object's ``step`` (the service has no such door):

- ``crash``: the ``--stage`` step raises on every step until the fault is cleared (the runner restarts it
  after each ``runner.restart_backoff_s``; a single crash would let the robot go again after one backoff);
- ``hang``: the ``--stage`` step blocks until the fault is cleared;
- ``nan_scan``: every LiDAR scan's points are NaN (a blind sensor);
- ``stale_scans``: no scan is published;
- ``lost_pose``: the source stops publishing ``state``;
- ``operator_stop``: the operator's stop (``NavStack.stop_robot``, what ``POST /drive/stop`` runs); cleared
  by an arm;
- ``heartbeat_lapse``: the operator's client stops renewing the deadman (the run renews it every
  ``HEARTBEAT_PERIOD_S`` otherwise, with ``safety.heartbeat_timeout_s`` = ``DEADMAN_S`` when the config has
  none); cleared by renewing and an arm.

For each fault: when the stop condition held by the stop timing table (``docs/ARCHITECTURE.md``,
"Stopping": the crash itself, the stall time after the hang began, the input's timeout after its last
sample), the time from there to the first zero command (target <= 200 ms) and to a stopped robot (the
simulator's true speed below ``STOPPED_MPS``; target <= 1.0 s from 1 m/s), the same from the injection,
the gate's reason, and whether the service is alive after the fault is cleared (every stage thread
alive, ``status()`` answers, the robot drives again).
"""

from __future__ import annotations

import argparse
import threading
import time
from dataclasses import replace
from typing import Any, Literal

import numpy as np

FaultName = Literal[
    "crash", "hang", "nan_scan", "stale_scans", "lost_pose", "operator_stop", "heartbeat_lapse"
]
FAULTS: tuple[FaultName, ...] = (
    "crash",
    "hang",
    "nan_scan",
    "stale_scans",
    "lost_pose",
    "operator_stop",
    "heartbeat_lapse",
)
#: Faults on the operator's side (no stage is wrapped).
OPERATOR_FAULTS = frozenset({"operator_stop", "heartbeat_lapse"})
#: How often the run's stand-in console renews the deadman, and the deadman it sets when there is none.
HEARTBEAT_PERIOD_S = 0.5
DEADMAN_S = 1.0
#: The output whose producer an input fault wraps.
_FAULT_OUTPUT = {"nan_scan": "scan", "stale_scans": "scan", "lost_pose": "state"}
#: True speed (m/s) below which the robot counts as stopped.
STOPPED_MPS = 0.02
#: Targets of the timing table.
ZERO_CMD_TARGET_MS = 200.0
STOPPED_TARGET_S = 1.0


class FaultInjected(RuntimeError):
    """The exception an injected crash raises."""


class FaultInjector:
    """Wraps ``stage.step`` (an instance attribute, so only this stage object changes) to inject ``fault``.

    ``fired_t``: runner time of the first faulty step; ``clear()`` ends the fault and releases a hang.
    """

    def __init__(self, stage: Any):
        self.stage = stage
        self._step = stage.step
        self.fault: FaultName | None = None
        self.fired_t: float | None = None
        self._release = threading.Event()
        stage.step = self._wrapped

    def inject(self, fault: FaultName) -> None:
        self._release.clear()
        self.fired_t = None
        self.fault = fault

    def clear(self) -> None:
        self.fault = None
        self._release.set()

    def uninstall(self) -> None:
        self.clear()
        self.stage.step = self._step

    def _wrapped(self, inputs: Any, t: float) -> Any:
        fault = self.fault
        if fault is not None and self.fired_t is None:
            self.fired_t = t
        if fault == "crash":
            raise FaultInjected("injected crash")
        if fault == "hang":
            self._release.wait(60.0)
        out = self._step(inputs, t)
        if not out or fault not in ("nan_scan", "stale_scans", "lost_pose"):
            return out
        out = dict(out)
        if fault == "nan_scan" and out.get("scan") is not None:
            scan = out["scan"]
            out["scan"] = replace(scan, points=np.full_like(np.asarray(scan.points), np.nan))
        elif fault == "stale_scans":
            out.pop("scan", None)
        elif fault == "lost_pose":  # the simulator source's pose is truth_state; a plain source's, state
            out.pop("truth_state", None)
            out.pop("state", None)
        return out


class OperatorFault:
    """The operator's side of the table: a console that arms the robot and renews the deadman every
    ``HEARTBEAT_PERIOD_S`` (its own thread, from construction to ``uninstall()``); ``operator_stop`` stops
    the robot, ``heartbeat_lapse`` pauses the renewals; ``clear()`` renews and arms again. ``fired_t``:
    runner time of the stop or of the last renewal before the pause."""

    name = "operator"

    def __init__(self, nav: Any):
        self.nav = nav
        self.stage = self
        self.fault: FaultName | None = None
        self.fired_t: float | None = None
        self._renewing = threading.Event()
        self._renewing.set()
        self._stop = threading.Event()
        nav.arm()  # armed with a renewed deadman, whatever happened before the renewals began
        self._thread = threading.Thread(target=self._renew, name="perf-heartbeat", daemon=True)
        self._thread.start()

    def _renew(self) -> None:
        while not self._stop.wait(HEARTBEAT_PERIOD_S):
            if self._renewing.is_set():
                self.nav.heartbeat()

    def inject(self, fault: FaultName) -> None:
        self.fault = fault
        if fault == "operator_stop":
            self.fired_t = self.nav.now()
            self.nav.stop_robot()
        else:
            self._renewing.clear()
            sample = self.nav.bus["heartbeat"].latest()
            self.fired_t = None if sample is None else sample.stamp

    def clear(self) -> None:
        self.fault = None
        self._renewing.set()
        self.nav.arm()

    def uninstall(self) -> None:
        self._stop.set()
        self._thread.join(2.0)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default="lidar-real-params", help="benchmark configuration (LiDAR)")
    parser.add_argument("--world", default="easy", help="world name or path")
    parser.add_argument("--goal", default="30m", help="goal the robot drives to between faults")
    parser.add_argument("--faults", default=",".join(FAULTS), help="comma-separated: " + ", ".join(FAULTS))
    parser.add_argument("--stage", default="mapping", help="stage that crashes / hangs")
    parser.add_argument("--speed", type=float, default=1.0, help="m/s the robot reaches before a fault")
    parser.add_argument("--timeout", type=float, default=30.0, help="s allowed for each phase of a fault")


def _robot_speed(nav: Any) -> float:
    """The robot's true speed (the simulator's, not the published state a fault may withhold)."""
    source = nav.runner.stage("source")
    sim = getattr(source, "sim", None)
    return abs(float(sim.state.v if sim is not None else getattr(source, "v", 0.0)))


def _producer(nav: Any, output: str) -> Any:
    """The stage that publishes ``output`` (the last declaring it: the source declares scans even when a
    sensors stage renders them)."""
    producers = [slot.stage for slot in nav.runner.slots if output in slot.stage.outputs]
    if not producers:
        raise KeyError(f"no stage publishes {output!r}")
    return producers[-1]


def _wait(cond: Any, timeout: float, dt: float = 0.002) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(dt)
    return False


def _alive(nav: Any) -> bool:
    runner = nav.runner
    try:
        nav.status()
    except Exception:  # noqa: BLE001 - a status that raises is a dead service
        return False
    return runner.all_alive


def _drive(nav: Any, goals: list[tuple[float, float]], speed: float, timeout: float) -> float:
    """Keep a goal active and wait until the robot reaches ``speed`` (or its best within ``timeout``)."""
    best, deadline = 0.0, time.monotonic() + timeout
    while time.monotonic() < deadline:
        goal = nav.current_goal()
        if goal is None or goal.state != "active":
            x, y = goals[0]
            goals.append(goals.pop(0))
            nav.set_goal(x, y)
        v = _robot_speed(nav)
        best = max(best, v)
        if v >= speed:
            return v
        time.sleep(0.01)
    return best


def _trigger_t(nav: Any, fault: FaultName, injector: FaultInjector | OperatorFault) -> float | None:
    """Runner time at which the timing table's stop condition held."""
    from stack.runtime.watchdog import stall_after_s

    safety = nav.config.safety
    if injector.fired_t is None:
        return None
    if fault in ("crash", "operator_stop"):
        return injector.fired_t
    if fault == "heartbeat_lapse":
        from stack.runtime import deadman_timeout

        return injector.fired_t + (deadman_timeout(nav.config) or 0.0)
    if fault == "hang":
        stage = injector.stage
        return injector.fired_t + stall_after_s(1.0 / stage.rate_hz(), safety)
    name, timeout = ("state", safety.state_timeout_s) if fault == "lost_pose" else ("cloud", None)
    sample = nav.bus[name].latest()
    if sample is None:
        return None
    return sample.stamp + (timeout if timeout is not None else safety.perception_timeout_s)


def measure_fault(
    nav: Any,
    injector: FaultInjector | OperatorFault,
    fault: FaultName,
    *,
    goals: list,
    speed: float,
    timeout: float,
) -> dict[str, Any]:
    """Inject ``fault`` once the robot is at speed; time the zero command and the stop; clear; check."""
    v0 = _drive(nav, goals, speed, timeout)
    cmd_box = nav.bus["cmd"]
    t_inject = nav.now()
    injector.inject(fault)
    zero: Any = None
    t_stopped = None
    version = cmd_box.version
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and (zero is None or t_stopped is None):
        sample = cmd_box.wait_newer(version, 0.005)
        if sample is not None and sample.version > version:
            version = sample.version
            c = sample.value
            if zero is None and sample.stamp >= t_inject and c.v == 0.0 and c.omega == 0.0:
                zero = sample
        if zero is not None and t_stopped is None and _robot_speed(nav) < STOPPED_MPS:
            t_stopped = nav.now()
    trigger = _trigger_t(nav, fault, injector)
    injector.clear()
    t_clear = nav.now()
    drives_again = _drive(nav, goals, min(speed, 0.3), timeout) >= min(speed, 0.3)

    def ms(a: float | None, b: float | None) -> float | None:
        return None if a is None or b is None else round((a - b) * 1000.0, 1)

    return {
        "fault": fault,
        "stage": getattr(injector.stage, "name", "?"),
        "speed_at_injection": round(v0, 3),
        "reason": None if zero is None else zero.value.reason,
        "condition_after_ms": ms(trigger, t_inject),
        "zero_cmd_ms": ms(None if zero is None else zero.stamp, trigger),
        "stopped_ms": ms(t_stopped, trigger),
        "zero_cmd_from_injection_ms": ms(None if zero is None else zero.stamp, t_inject),
        "stopped_from_injection_ms": ms(t_stopped, t_inject),
        "recovered_s": round(nav.now() - t_clear, 2) if drives_again else None,
        "alive": _alive(nav) and drives_again,
    }


def run_faults(
    nav: Any,
    faults: list[FaultName],
    *,
    stage: str,
    goals: list[tuple[float, float]],
    speed: float,
    timeout: float,
) -> list[dict[str, Any]]:
    """Measure each fault in turn on a started ``nav`` (one injector per targeted stage object; the
    operator's renewals run from the start when an operator fault is asked for)."""
    injectors: dict[int, FaultInjector | OperatorFault] = {}
    operator = OperatorFault(nav) if OPERATOR_FAULTS & set(faults) else None
    if operator is not None:
        injectors[id(operator)] = operator
    rows = []
    try:
        for fault in faults:
            target: Any
            if fault in OPERATOR_FAULTS:
                rows.append(measure_fault(nav, operator, fault, goals=goals, speed=speed, timeout=timeout))
                continue
            if fault in ("crash", "hang"):
                target = nav.runner.stage(stage)
            else:
                target = _producer(nav, _FAULT_OUTPUT[fault])
            injector = injectors.setdefault(id(target), FaultInjector(target))
            rows.append(measure_fault(nav, injector, fault, goals=goals, speed=speed, timeout=timeout))
    finally:
        for injector in injectors.values():
            injector.uninstall()
    return rows


def run(args: argparse.Namespace) -> dict:
    from app.commands import UsageError
    from stack.bench import stack_config
    from stack.config import apply_params
    from stack.runtime import NavStack
    from stack.worlds import load_world

    faults = [f.strip() for f in args.faults.split(",") if f.strip()]
    unknown = sorted(set(faults) - set(FAULTS))
    if unknown:
        raise UsageError(f"--faults: unknown fault(s) {', '.join(unknown)}; known: {', '.join(FAULTS)}")
    world = load_world(args.world)
    cfg = stack_config(args.config, world.name)
    cfg = apply_params(cfg, {"safety.goal_timeout_s": 3600.0})
    if "heartbeat_lapse" in faults and cfg.safety.heartbeat_timeout_s is None:
        cfg = apply_params(cfg, {"safety.heartbeat_timeout_s": DEADMAN_S})
    nav = NavStack(cfg, world=world, seed=0, runner="threaded")
    g = world.spec.goals[args.goal]
    s = world.spec.start
    t0 = time.monotonic()
    nav.start(timeout=120.0)
    try:
        rows = run_faults(
            nav,
            faults,
            stage=args.stage,
            goals=[(g.x, g.y), (s.x, s.y)],
            speed=args.speed,
            timeout=args.timeout,
        )
    finally:
        nav.stop()
    safety = cfg.safety
    return {
        "config": args.config,
        "world": world.name,
        "command_hz": cfg.runner.command_hz,
        "stall_min_s": safety.stall_min_s,
        "targets": {"zero_cmd_ms": ZERO_CMD_TARGET_MS, "stopped_ms": STOPPED_TARGET_S * 1000.0},
        "wall_s": round(time.monotonic() - t0, 1),
        "faults": rows,
    }


def format_text(result: dict) -> str:
    t = result["targets"]
    lines = [
        f"Fault injection, threaded stack, {result['config']} in {result['world']} "
        f"(targets: zero command <= {t['zero_cmd_ms']:.0f} ms, stopped <= {t['stopped_ms']:.0f} ms after "
        f"the stop condition holds), {result['wall_s']} s",
        f"  {'fault':15s} {'stage':10s} {'v0':>5s} {'cond ms':>8s} {'zero ms':>8s} {'stop ms':>8s} "
        f"{'zero/inj':>9s} {'stop/inj':>9s} {'alive':>6s}  reason",
    ]
    for r in result["faults"]:

        def f(v: float | None, w: int = 8) -> str:
            return f"{'-':>{w}s}" if v is None else f"{v:>{w}.0f}"

        zero, stop = r["zero_cmd_ms"], r["stopped_ms"]
        met = zero is not None and stop is not None and zero <= t["zero_cmd_ms"] and stop <= t["stopped_ms"]
        flag = "" if met else "  MISS"
        lines.append(
            f"  {r['fault']:15s} {r['stage']:10s} {r['speed_at_injection']:5.2f} "
            f"{f(r['condition_after_ms'])} {f(r['zero_cmd_ms'])} {f(r['stopped_ms'])} "
            f"{f(r['zero_cmd_from_injection_ms'], 9)} "
            f"{f(r['stopped_from_injection_ms'], 9)} {'yes' if r['alive'] else 'NO':>6s}  {r['reason']}{flag}"
        )
    return "\n".join(lines)
