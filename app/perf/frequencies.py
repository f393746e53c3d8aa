"""Output frequency of each stage in the threaded runner on this machine (the paper's Table III).

The whole stack runs in the medium world with one thread per stage at the configured (Jetson) rates,
driving towards the 30 m goal, for ``--seconds`` in LiDAR mode (real-params) and in monocular mode (STCD).
For each stage: the measured output frequency (outputs / elapsed wall time), the configured rate, the
median and p95 step time, and the rate the step time would allow (1 / median step time).
"""

from __future__ import annotations

import argparse
import time

#: The paper's Table III (Jetson AGX Orin), Hz: (stage, mode) -> frequency.
PAPER_HZ = {
    ("perception", "lidar"): 20.0,
    ("perception", "mono"): 10.0,
    ("mapping", "lidar"): 16.0,
    ("mapping", "mono"): 6.0,
    ("local_planner", "lidar"): 12.0,
    ("local_planner", "mono"): 12.0,
}
MODES = {"lidar": "lidar-real-params", "mono": "mono-stcd"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=60.0, help="wall seconds per mode")
    parser.add_argument("--world", default="medium", help="world name or path")
    parser.add_argument("--goal", default="30m", help="goal the robot drives to while measuring")
    parser.add_argument("--modes", default="lidar,mono", help="comma-separated: lidar, mono")


def measure(mode: str, world_name: str, goal: str, seconds: float) -> dict:
    """Run the threaded stack for ``seconds``; per-stage frequency and step times."""
    import numpy as np

    from stack.bench import stack_config
    from stack.config import apply_params
    from stack.runtime import SetGoal, ThreadedRunner, build_stages
    from stack.worlds import load_world

    world = load_world(world_name)
    cfg = stack_config(MODES[mode], world.name)  # type: ignore[arg-type]
    cfg = apply_params(cfg, {"safety.goal_timeout_s": max(seconds * 2, 60.0)})
    stages = build_stages(cfg, world=world, seed=0)
    step_ms: dict[str, list[float]] = {s.name: [] for s in stages}
    for s in stages:
        step = s.step

        def timed(inputs, t, _step=step, _name=s.name):
            t0 = time.perf_counter()
            try:
                return _step(inputs, t)
            finally:
                step_ms[_name].append((time.perf_counter() - t0) * 1e3)

        s.step = timed
    runner = ThreadedRunner(stages, cfg)
    runner.start(timeout=120.0)
    g = world.spec.goals[goal]
    runner.submit("mission", SetGoal("perf", g.x, g.y))
    t0 = runner.now()
    steps0 = {name: v["steps"] for name, v in runner.stats().items()}
    time.sleep(seconds)
    stats = runner.stats()
    elapsed = runner.now() - t0
    state = runner.latest("state")
    goal_status = runner.latest("goal")
    runner.stop()
    out = {}
    for name, v in stats.items():
        ms = step_ms.get(name) or []
        med = float(np.median(ms)) if ms else None
        out[name] = {
            "hz": round((v["steps"] - steps0.get(name, 0)) / max(elapsed, 1e-9), 2),
            "configured_hz": v.get("rate_hz"),
            "step_ms_median": None if med is None else round(med, 2),
            "step_ms_p95": round(float(np.percentile(ms, 95)), 2) if ms else None,
            "max_hz_from_step": None if not med else round(1000.0 / med, 1),
            "paper_hz": PAPER_HZ.get((name, mode)),
            "errors": v.get("errors", 0),
        }
    return {
        "mode": mode,
        "config": MODES[mode],
        "seconds": round(elapsed, 1),
        "goal_state": None if goal_status is None else goal_status.state,
        "robot_xy": None if state is None else [round(state.pose.x, 2), round(state.pose.y, 2)],
        "stages": out,
    }


def run(args: argparse.Namespace) -> dict:
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    return {
        "world": args.world,
        "goal": args.goal,
        "modes": [measure(m, args.world, args.goal, args.seconds) for m in modes],
    }


def format_text(result: dict) -> str:
    lines = [f"Stage output frequencies, threaded runner, world {result['world']} (goal {result['goal']})"]
    for m in result["modes"]:
        lines.append(
            f"\n{m['mode']} ({m['config']}), {m['seconds']} s, goal {m['goal_state']}, "
            f"robot at {m['robot_xy']}"
        )
        lines.append(
            f"  {'stage':16s} {'Hz':>7s} {'config':>7s} {'paper':>6s} {'step ms':>8s} {'p95':>7s} "
            f"{'max Hz':>7s}"
        )
        for name, s in m["stages"].items():

            def f(v, w=7, d=1):
                return f"{'-':>{w}s}" if v is None else f"{v:>{w}.{d}f}"

            lines.append(
                f"  {name:16s} {f(s['hz'])} {f(s['configured_hz'])} {f(s['paper_hz'], 6)} "
                f"{f(s['step_ms_median'], 8)} {f(s['step_ms_p95'])} {f(s['max_hz_from_step'])}"
                + (f"  errors {s['errors']}" if s["errors"] else "")
            )
    return "\n".join(lines)
