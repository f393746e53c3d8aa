"""``offroad-nav replay PATH --stack``: a recorded drive through the whole pipeline, offline, in the
stepped runner (deterministic, as fast as the stages allow), writing per time step

- ``costmaps/NNNNNN.npz``: each mapping cycle's local (inflated) and global costmaps (uint8 costs, origin,
  resolution, frame, t);
- ``plans.jsonl``: each global plan and local band (t, kind, status, poses);
- ``commands.jsonl``: each command of the gate (t, v, omega, reason), computed, never applied;
- ``topview.png``: the last global costmap with the recorded track and the last plans;
- ``summary.json``: counts, the source's playback report (issues by kind and topic), the final pose.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from stack.config import StackConfig
from stack.runtime.observer import RunnerObserver


def _poses(xy: Any) -> list[list[float]]:
    return [] if xy is None else [[round(float(v), 6) for v in row] for row in np.asarray(xy)]


class StepWriter(RunnerObserver):
    """Writes the pipeline's outputs as they are published (see the module docstring)."""

    def __init__(self, out: Path) -> None:
        self.out = out
        (out / "costmaps").mkdir(parents=True, exist_ok=True)
        self._plans = (out / "plans.jsonl").open("w")
        self._cmds = (out / "commands.jsonl").open("w")
        self.maps = 0
        self.track: list[tuple[float, float, float]] = []
        self.last: dict[str, Any] = {}

    def on_publish(self, topic: str, value: Any, t: float) -> None:
        if value is None:
            return
        if topic == "map":
            loc, glob = value.local_inflated, value.global_
            np.savez_compressed(
                self.out / "costmaps" / f"{self.maps:06d}.npz",
                t=t,
                local=loc.data,
                local_origin=np.asarray(loc.origin),
                local_resolution=loc.resolution,
                global_=glob.data,
                global_origin=np.asarray(glob.origin),
                global_resolution=glob.resolution,
                frame=loc.frame,
            )
            self.maps += 1
        elif topic == "global_plan":
            self._line(self._plans, t=t, kind="global", status=value.status, poses=_poses(value.path))
        elif topic == "local_plan":
            plan = value.plan
            self._line(self._plans, t=t, kind="local", status=str(plan.status), poses=_poses(plan.trajectory))
        elif topic == "cmd":
            self._line(self._cmds, t=t, v=float(value.v), omega=float(value.omega), reason=value.reason)
        elif topic == "state":
            self.track.append((t, value.pose.x, value.pose.y))
        self.last[topic] = value

    @staticmethod
    def _line(fh, **row: Any) -> None:
        fh.write(json.dumps(row) + "\n")

    def close(self) -> None:
        self._plans.close()
        self._cmds.close()


def run_stack_replay(
    config: StackConfig,
    out: Path,
    *,
    goal: tuple[float, float] | None = None,
    t_max: float = 3600.0,
    settle_s: float = 1.0,
    seed: int = 0,
) -> dict[str, Any]:
    """Replay ``config.source`` (kind replay) through the pipeline until the recording ends (plus
    ``settle_s`` for the last scan to reach the map) or ``t_max``; writes into ``out`` and returns the
    summary. ``seed``: the simulated depth stand-in's (a mono simulator recording replays exactly with the
    seed it was recorded with)."""
    from app.plots.costmap_view import save_costmap_png
    from stack.runtime import SetGoal, SteppedRunner, build_stages

    out.mkdir(parents=True, exist_ok=True)
    stages = build_stages(config, seed=seed)
    source = stages[0]
    runner = SteppedRunner(stages, config)
    writer = StepWriter(out)
    runner.add_observer(writer)
    if goal is not None:
        runner.submit("mission", SetGoal("replay-goal", goal[0], goal[1]))
    try:
        errors = runner.run_until(lambda r: source.ended, t_max=t_max).errors
        errors += runner.run_for(settle_s).errors
    finally:
        writer.close()
    state = runner.bus.latest("state")
    summary = {
        "t_end": round(runner.t, 6),
        "maps": writer.maps,
        "published": source.info()["published"],
        "source": source.info(),
        "final_pose": None
        if state is None
        else {"x": state.pose.x, "y": state.pose.y, "yaw": state.pose.yaw},
        "errors": [f"{t:.3f}s {stage}: {msg}" for t, stage, msg in errors][:50],
    }
    snap = writer.last.get("map")
    if snap is not None:
        gp, lp = writer.last.get("global_plan"), writer.last.get("local_plan")
        save_costmap_png(
            out / "topview.png",
            snap.global_,
            track=np.asarray([p[1:] for p in writer.track]) if writer.track else None,
            plan=None if gp is None else gp.path,
            band=None if lp is None else lp.plan.trajectory,
            goal=goal,
            title=f"{Path(str(config.source.path)).name}: {writer.maps} maps, t = {runner.t:.1f} s",
        )
        summary["topview"] = str(out / "topview.png")
    (out / "summary.json").write_text(json.dumps(summary, indent=1, default=str))
    return summary


def stack_command(args: Any, *, check_recording: Any) -> int:
    """``offroad-nav replay BAG --stack``: parse the options, run, print the summary (``UsageError`` on a
    bad recording, robot file, goal or an ``--ekf`` given with it)."""
    from app.commands import UsageError
    from stack.config import load_preset
    from stack.core.robot_file import RobotFileError
    from stack.runtime.stages.replay_source import replay_config

    if args.ekf is not None:
        raise UsageError(
            "--ekf with --stack: the robot file's state_topic gives the pose (no EKF stage here)"
        )
    check_recording(args.bag, set())
    try:
        config = replay_config(load_preset(args.preset, mode=args.mode), args.bag, rate=0.0, robot=args.robot)
    except RobotFileError as err:
        raise UsageError(str(err)) from None
    goal = None
    if args.goal is not None:
        try:
            gx, gy = (float(v) for v in args.goal.split(","))
        except ValueError:
            raise UsageError(f"--goal {args.goal!r}: expected X,Y in metres (odom)") from None
        goal = (gx, gy)
    summary = run_stack_replay(config, Path(args.out), goal=goal, t_max=args.t_max, seed=args.seed)
    report = summary["source"]["report"]
    print(
        f"replayed {report['yielded']} of {report['read']} messages to t={summary['t_end']:.3f} s: "
        f"{summary['maps']} costmaps, published {summary['published']}"
    )
    for key, n in sorted(report["issues"].items()):
        print(f"  {key}: {n}")
    print(f"wrote {args.out} (costmaps/, plans.jsonl, commands.jsonl, summary.json, topview.png)")
    return 0
