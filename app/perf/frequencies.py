"""Output frequency of each stage of the live service on this machine (the paper's Table III).

Builds the service exactly as ``offroad-nav serve`` (``make run``) does, through the same construction path
(``app.commands.serve.build_console``): the stack's threads, the REST API on uvicorn, the front process,
the compute threads' lower priority and the Viser 3D scene, which ``serve`` starts unless ``--no-viewer``
and which runs its scene updates whether or not a browser is connected, so it is part of the load. Only the
ports (any free loopback port), the state file and the user presets folder (fresh, in a temporary folder, so
a user's saved state cannot change the run) differ. For each of ``--modes`` (``serve --mode lidar`` and
``serve --mode mono --depth-model standin``, the simulator's stand-in for the depth network), the robot
drives to ``--goal`` and back to the start, again and again (a goal that ends is followed by the next, so
the planners are measured navigating, never idle), and, after ``--settle`` seconds, for ``--seconds``, a
runner observer records every
stage step and publication (``app.perf._live_meter``). Per stage: the achieved output rate, the configured
rate, the median / p95 wall time and the median CPU time of a producing step, beside the paper's Jetson
Orin figures; per mode the sensor -> costmap chain ("end to end": distinct scans or camera frames whose
costmap was published, per second, and the latency from the sample's publication to its costmap's); pass /
fail against the 2-core targets (``app.perf._freq_report.TARGETS``). Then, on its own with the service
stopped, the real Depth Anything V2-S on ONNX Runtime at 644 x 364 (``app.perf._depth_timing``). ``--out
DIR`` writes ``frequencies.json`` and a ``README.md`` with the command, commit and machine.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import json
import logging
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from app.perf import _freq_report
from app.perf._freq_report import PAPER_HZ, evaluate_targets, format_markdown, git_commit, machine_facts

log = logging.getLogger(__name__)

#: The sensor topic whose samples become costmaps, per perception mode.
CHAIN_TOPIC = {"lidar": "scan", "mono": "frame"}
ROOT = Path(__file__).resolve().parents[2]
#: How long the service may take to start (stack threads, API, front process) on a loaded machine.
START_TIMEOUT_S = 300.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=60.0, help="measured wall seconds per mode")
    parser.add_argument(
        "--settle", type=float, default=5.0, help="seconds of driving before the measurement starts"
    )
    parser.add_argument("--world", default="medium", help="world name or path")
    parser.add_argument("--goal", default="30m", help="goal the robot drives to while measuring")
    parser.add_argument("--modes", default="lidar,mono", help="comma-separated: lidar, mono")
    parser.add_argument("--preset", default="sim-tuned", help="parameter preset, as serve --preset")
    parser.add_argument("--no-viewer", action="store_true", help="as serve --no-viewer (default: viewer on)")
    parser.add_argument(
        "--depth-frames",
        type=int,
        default=30,
        help="frames timed through Depth Anything V2-S on ONNX Runtime (0: skip that section)",
    )
    parser.add_argument(
        "--depth-checkpoint",
        type=Path,
        default=None,
        help="Depth Anything V2-S weights (HF folder, state dict or .onnx); default random weights",
    )
    parser.add_argument("--out", type=Path, default=None, help="write frequencies.json and README.md here")


def _serve_args(args: argparse.Namespace, mode: str, tmp: Path) -> argparse.Namespace:
    """``serve``'s own parsed arguments for this run (its parser, so every default is serve's)."""
    from app.commands import serve

    parser = argparse.ArgumentParser(prog="offroad-nav")
    serve.register(parser.add_subparsers(dest="command"))
    argv = ["serve", "--world", args.world, "--mode", mode, "--preset", args.preset, "--port", "0"]
    argv += ["--viser-port", "0", "--fresh", "--state-file", str(tmp / "state.json")]
    argv += ["--presets-dir", str(tmp / "presets")]
    if mode == "mono":
        argv += ["--depth-model", "standin"]
    if args.no_viewer:
        argv.append("--no-viewer")
    return parser.parse_args(argv)


class _Patrol:
    """Keeps a goal active while the stages are measured: a goal that ends (reached, aborted, timed out)
    is followed at once by the next of ``targets`` (the world's goal and its start, in turn), so the
    planners' rates are those of a robot that is navigating, not idling after its goal. ``ended`` counts
    the goals that ended, by state."""

    def __init__(self, nav: Any, targets: list[tuple[float, float]]) -> None:
        self.nav, self.targets, self.next = nav, targets, 0
        self.ended: dict[str, int] = {}
        self._send()

    def _send(self) -> None:
        x, y = self.targets[self.next % len(self.targets)]
        self.next += 1
        self.nav.set_goal(x, y)

    def drive(self, seconds: float) -> None:
        """Keep a goal active for ``seconds`` of wall time."""
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            time.sleep(min(0.2, left))
            goal = self.nav.current_goal()
            if goal is not None and goal.state != "active":
                self.ended[goal.state] = self.ended.get(goal.state, 0) + 1
                self._send()


def measure(mode: str, args: argparse.Namespace) -> dict[str, Any]:
    """Run the live service in ``mode`` and measure it (see the module docstring)."""
    from app.commands.serve import build_console
    from app.perf._live_meter import StepRecorder, chain_stats, stage_stats
    from stack.worlds import load_world

    switch = sys.getswitchinterval()
    # the viewer's server prints its banner on stdout, which belongs to the report (--json)
    with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stdout(sys.stderr):
        console = build_console(_serve_args(args, mode, Path(tmp)))
        nav = console.nav
        recorder = StepRecorder(nav.now)
        nav.runner.add_observer(recorder)
        console.service.start(timeout=START_TIMEOUT_S)
        try:
            spec = load_world(args.world).spec
            g = spec.goals[args.goal]
            patrol = _Patrol(nav, [(g.x, g.y), (spec.start.x, spec.start.y)])
            patrol.drive(args.settle)
            t0 = nav.now()
            patrol.drive(args.seconds)
            t1 = nav.now()
            stats = nav.runner.stats()
            goal, state = nav.current_goal(), nav.latest("state")
            config = nav.config
        finally:
            console.service.stop()
            sys.setswitchinterval(switch)
    stages = {}
    for name, v in stats.items():
        stages[name] = stage_stats(recorder.records.steps.get(name, []), t0, t1) | {
            "configured_hz": v["rate_hz"],
            "paper_hz": PAPER_HZ.get((name, mode)),
            "errors": v["errors"],
            "timing": v["timing"],
        }
    return {
        "mode": mode,
        "preset": config.name,
        "depth_model": config.perception.mono.depth_model if mode == "mono" else None,
        "settle_s": args.settle,
        "seconds": round(t1 - t0, 1),
        "goal_state": None if goal is None else goal.state,
        "goals": patrol.ended,
        "robot_xy": None if state is None else [round(state.pose.x, 2), round(state.pose.y, 2)],
        "replan_hz": config.planning.astar.replan_rate_hz,
        "stages": stages,
        "chain": chain_stats(recorder.records, CHAIN_TOPIC[mode], t0, t1),
    }


def depth_network(args: argparse.Namespace) -> dict[str, Any]:
    """The Depth Anything V2-S section on a camera frame of the world (``skipped`` with 0 frames)."""
    if args.depth_frames <= 0:
        return {"skipped": "--depth-frames 0"}
    from app.commands import UsageError
    from app.perf._depth_timing import depth_network_timing
    from stack.sim import Simulator
    from stack.worlds import load_world

    if args.depth_checkpoint is not None and not args.depth_checkpoint.exists():
        raise UsageError(f"--depth-checkpoint {args.depth_checkpoint}: no such file or folder")
    rgb = Simulator(load_world(args.world), seed=0).camera_frame().rgb
    return depth_network_timing(rgb, frames=args.depth_frames, checkpoint=args.depth_checkpoint)


def command_line(args: argparse.Namespace) -> str:
    """The command that reproduces this run."""
    parts = ["offroad-nav perf frequencies", f"--seconds {args.seconds:g}", f"--settle {args.settle:g}"]
    parts += [f"--world {args.world}", f"--goal {args.goal}", f"--modes {args.modes}"]
    parts += [f"--preset {args.preset}", f"--depth-frames {args.depth_frames}"]
    if args.no_viewer:
        parts.append("--no-viewer")
    if args.depth_checkpoint is not None:
        parts.append(f"--depth-checkpoint {args.depth_checkpoint}")
    return " ".join(parts)


def run(args: argparse.Namespace) -> dict[str, Any]:
    from app.commands import UsageError

    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    unknown = [m for m in modes if m not in CHAIN_TOPIC]
    if unknown or not modes:
        raise UsageError(f"--modes {args.modes!r}: expected a comma-separated list of lidar, mono")
    from stack.worlds import load_world

    goals = load_world(args.world).spec.goals
    if args.goal not in goals:
        raise UsageError(f"--goal {args.goal!r}: world {args.world} has goals {', '.join(goals)}")
    result: dict[str, Any] = {
        "command": command_line(args),
        "commit": git_commit(ROOT),
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": machine_facts(),
        "service": "offroad-nav serve: stack threads, REST API, front process, "
        + ("no viewer" if args.no_viewer else "Viser viewer"),
        "world": args.world,
        "goal": args.goal,
        "modes": [measure(m, args) for m in modes],
    }
    result["depth_network"] = depth_network(args)
    result["targets"] = evaluate_targets(result)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "frequencies.json").write_text(json.dumps(result, indent=1, default=float) + "\n")
        (args.out / "README.md").write_text(format_markdown(result))
        log.info("wrote %s", args.out)
    return result


def format_text(result: dict[str, Any]) -> str:
    """The plain-text report (``app.perf._freq_report.format_text``)."""
    return _freq_report.format_text(result)
