"""Replay speed: messages per second through the whole pipeline in the stepped runner, on a simulator drive.

For each mode a drive is recorded first (the stepped runner on the simulator towards the world's 10 m goal,
written through the recording observer), then replayed with ``source.rate = 0`` (the runner's clock follows
the recording's stamps, so it runs as fast as the stages allow) through perception, the ground filter,
mapping, both planners and the command gate. Reported: the recording's span, the replay's wall and process
CPU time, the messages read and published per second, and the speed as a multiple of real time — beside the
recorded drive's own wall time (the same stages plus the simulator), so the replay's cost is read against
the live pipeline's. ``--recording`` replays a recording of your own instead (with ``--robot``).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import Any

#: Replay speed target for LiDAR on the 2-core development machines (multiple of real time).
TARGET_SPEED = {"lidar": 2.0}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--modes", default="lidar,mono", help="comma-separated: lidar, mono")
    parser.add_argument("--world", default="easy", help="world of the recorded drive")
    parser.add_argument("--drive-s", type=float, default=20.0, help="simulated seconds of the recorded drive")
    parser.add_argument("--recording", default=None, help="replay this recording instead (one mode: lidar)")
    parser.add_argument("--robot", default=None, help="--recording: its robot file")


def _config(mode: str, world: str) -> Any:
    from stack.bench.protocol import stack_config
    from stack.config import apply_params

    name = "lidar-real-params" if mode == "lidar" else "mono-stcd"
    # iteration-limited TEB, as in the benchmark: the figures do not depend on the wall-clock budget
    return apply_params(stack_config(name, world), {"planning.teb.max_planning_time": None})


def record_drive(path: Path, mode: str, world: str, drive_s: float) -> dict[str, float]:
    """A stepped-runner simulator drive of ``drive_s`` s towards ``world``'s 10 m goal, recorded to
    ``path``; returns its wall and process CPU seconds."""
    from stack.core.robot_file import SIM_ROBOT_FILE, load_robot_file
    from stack.recording.observer import RecordingObserver, mount_transforms
    from stack.runtime import SetGoal, SteppedRunner, build_stages
    from stack.sim import SimConfig
    from stack.worlds import load_world

    config = _config(mode, world)
    goal = load_world(world).spec.goals["10m"]
    stages = build_stages(config, world=world, seed=0, sim_config=SimConfig(threads=1))
    runner = SteppedRunner(stages, config)
    rec = RecordingObserver(path, static=mount_transforms(load_robot_file(SIM_ROBOT_FILE).extrinsics()))
    runner.add_observer(rec)
    runner.submit("mission", SetGoal("perf", goal.x, goal.y))
    w0, c0 = time.perf_counter(), time.process_time()
    try:
        runner.run_until(None, drive_s)
    finally:
        rec.close()
    return {"wall_s": time.perf_counter() - w0, "cpu_s": time.process_time() - c0}


def replay_speed(config: Any, path: Path, robot: str | None = None) -> dict[str, Any]:
    """Replay ``path`` through the whole pipeline as fast as the stepped runner allows."""
    from stack.runtime import SteppedRunner, build_stages
    from stack.runtime.stages.replay_source import replay_config

    stages = build_stages(replay_config(config, str(path), rate=0.0, robot=robot), seed=0)
    source = stages[0]
    runner = SteppedRunner(stages, stages[0].config)
    w0, c0 = time.perf_counter(), time.process_time()
    result = runner.run_until(lambda r: source.ended, t_max=24 * 3600.0)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    info = source.info()
    report = info["report"]
    span = float(info["played_s"] or 0.0)
    published = sum(info["published"].values())
    return {
        "recording_s": span,
        "wall_s": wall,
        "cpu_s": cpu,
        "messages_read": report["read"],
        "messages_per_s": report["read"] / wall if wall > 0 else float("nan"),
        "published": info["published"],
        "published_per_s": published / wall if wall > 0 else float("nan"),
        "speed_x_realtime": span / wall if wall > 0 else float("nan"),
        "errors": len(result.errors),
        "issues": report["issues"],
    }


def run(args: argparse.Namespace) -> dict:
    out: dict[str, Any] = {}
    if args.recording is not None:
        out["lidar"] = replay_speed(_config("lidar", args.world), Path(args.recording), args.robot)
        out["lidar"]["target_x"] = TARGET_SPEED["lidar"]
        return out
    with tempfile.TemporaryDirectory(prefix="perf-replay-") as tmp:
        for mode in [m.strip() for m in args.modes.split(",") if m.strip()]:
            if mode not in ("lidar", "mono"):
                raise SystemExit(f"--modes: unknown mode {mode!r} (lidar, mono)")
            path = Path(tmp) / f"{mode}.mcap"
            drive = record_drive(path, mode, args.world, args.drive_s)
            r = replay_speed(_config(mode, args.world), path)
            r["drive_wall_s"], r["drive_cpu_s"] = drive["wall_s"], drive["cpu_s"]
            r["recording_mb"] = path.stat().st_size / 1e6
            r["target_x"] = TARGET_SPEED.get(mode)
            out[mode] = r
    return out


def format_text(result: dict) -> str:
    lines = [
        "replay through the whole pipeline, stepped runner, as fast as the stages allow (cpu = process CPU)",
        f"{'mode':6s} {'rec s':>7s} {'wall s':>7s} {'cpu s':>7s} {'msg/s':>7s} {'x real':>7s} {'target':>7s} "
        f"{'live drive wall s':>17s} {'replay/live':>11s}",
    ]
    for mode, r in result.items():
        target = "" if r.get("target_x") is None else f">= {r['target_x']:.0f}"
        live = r.get("drive_wall_s")
        ratio = "" if live is None else f"{r['wall_s'] / live:11.2f}"
        lines.append(
            f"{mode:6s} {r['recording_s']:7.1f} {r['wall_s']:7.1f} {r['cpu_s']:7.1f} "
            f"{r['messages_per_s']:7.0f} {r['speed_x_realtime']:7.2f} {target:>7s} "
            f"{'' if live is None else f'{live:17.1f}'} {ratio}"
        )
        pub = ", ".join(f"{k} {v}" for k, v in sorted(r["published"].items()))
        lines.append(f"       published: {pub}; stage errors {r['errors']}")
        if r["issues"]:
            lines.append("       issues: " + ", ".join(f"{k} {v}" for k, v in sorted(r["issues"].items())))
    return "\n".join(lines)
