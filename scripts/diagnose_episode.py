"""Diagnose one benchmark episode: run it through ``stack.bench.run_episode`` and save what went wrong.

Writes into ``--out`` (default ``out/diagnose/<config>_<world>_<goal>_<seed>``):

- ``log.txt``: the episode result and a log of planner statuses over time (global A* status / reason,
  TEB status / reason / recovery stage, commanded (v, omega), the mission's recovery counter), one line per
  change;
- ``top.png``: the trajectory over the world's top view, the last global plan, the goal;
- ``costmaps.png``: the global costmap (inflated, as A* sees it) and the local costmap with the TEB band,
  the candidates and the local goal at the end (failure) moment, plus the same at up to 3 earlier moments
  where the TEB status changed to a failure.

Usage::

    .venv/bin/python scripts/diagnose_episode.py lidar-real-params easy 30m --seed 0
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from app.plots.world_view import Trajectory, draw_world
from stack.bench import EpisodeHooks, EpisodeSpec, Protocol, run_episode, run_seed
from stack.worlds import load_world

#: command-gate reasons that force a zero velocity (stack.runtime.stages.command)
_GATE_STOPS = ("idle", "canceled", "stale_state", "stale_perception", "stale_plan", "aborted", "succeeded")


class Recorder:
    """Wraps the planning and mission stages' ``step`` to log statuses and keep failure snapshots."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self.snaps: list[dict[str, Any]] = []  # failure moments (first few) + last
        self.last: dict[str, Any] = {}
        self._prev_key: tuple | None = None
        self.state: dict[str, Any] = {"g": "-", "gr": "", "l": "-", "lr": "", "rec": "", "v": 0.0, "w": 0.0}
        self.counts: dict[str, int] = {}
        self._last_sample = -1e9

    def attach(self, runner: Any) -> None:
        for slot in runner.slots:
            st = slot.stage
            if st.name in ("global_planner", "local_planner", "mission", "command"):
                self._wrap(st, runner)

    def _wrap(self, stage: Any, runner: Any) -> None:
        step = stage.step
        rec = self

        def wrapped(inputs: Any, t: float) -> Any:
            out = step(inputs, t)
            rec.on_step(stage.name, inputs, out, t)
            return out

        stage.step = wrapped

    def on_step(self, name: str, inputs: Any, out: Any, t: float) -> None:
        s = self.state
        if name == "global_planner" and out:
            gp = out.get("global_plan")
            if gp is not None:
                s["g"], s["gr"] = gp.status, gp.reason
                self.last["global_plan"] = gp
                self.last["gmap"] = inputs["map"]
                self.counts["astar_" + gp.status] = self.counts.get("astar_" + gp.status, 0) + 1
        elif name == "local_planner" and out:
            lp = out.get("local_plan")
            if lp is not None:
                p = lp.plan
                s["l"], s["lr"], s["rec"] = p.status, p.reason, p.recovery
                s["v"], s["w"] = float(p.cmd.v), float(p.cmd.omega)
                key = "teb_" + p.status + (":" + p.reason if p.reason else "")
                self.counts[key] = self.counts.get(key, 0) + 1
                snap = {
                    "t": t,
                    "plan": p,
                    "map": inputs["map"],
                    "gp": inputs["global_plan"],
                    "state": inputs["state"],
                }
                self.last["local"] = snap
                if (
                    p.status != "ok"
                    and len(self.snaps) < 3
                    and (not self.snaps or t - self.snaps[-1]["t"] > 3.0)
                ):
                    self.snaps.append(snap)
        elif name == "command" and out and out.get("cmd") is not None:
            c = out["cmd"]
            s["gate"] = c.reason if c.reason in _GATE_STOPS else "pass"
            if t - self._last_sample >= 1.0:  # a periodic sample of the executed command and the state
                self._last_sample = t
                st = inputs["state"]
                if st is not None:
                    self.lines.append(
                        f"{t:7.2f}   sample ({st.pose.x:6.2f},{st.pose.y:6.2f}) v={st.v:4.2f} "
                        f"w={st.omega:5.2f} executed cmd=({c.v:.2f},{c.omega:.2f}) {c.reason}"
                    )
            return
        elif name == "mission" and out and out.get("goal") is not None:
            g = out["goal"]
            s["recoveries"] = g.recoveries
            s["goal"] = g.state + (":" + g.reason if g.reason else "")
        key = (s["g"], s["gr"], s["l"], s["lr"], s["rec"], s.get("recoveries"), s.get("goal"), s.get("gate"))
        if key != self._prev_key:
            self._prev_key = key
            pos = ""
            try:
                st = inputs["state"]
                pos = f"({st.pose.x:6.2f},{st.pose.y:6.2f},{np.degrees(st.pose.yaw):6.1f}deg v={st.v:4.2f})"
            except Exception:  # noqa: BLE001 - stages without a state input
                pass
            self.lines.append(
                f"{t:7.2f} {pos} A*={s['g']}{'(' + s['gr'] + ')' if s['gr'] else ''} "
                f"TEB={s['l']}{'(' + s['lr'] + ')' if s['lr'] else ''} rec={s['rec']} "
                f"cmd=({s['v']:.2f},{s['w']:.2f}) recoveries={s.get('recoveries')} goal={s.get('goal')} "
                f"gate={s.get('gate')}"
            )


def _show_costmap(ax: Any, cm: Any, title: str) -> None:
    data = cm.data.astype(float)
    img = np.where(data == 255, np.nan, data)
    ny, nx = cm.data.shape
    ext = (cm.origin[0], cm.origin[0] + nx * cm.resolution, cm.origin[1], cm.origin[1] + ny * cm.resolution)
    ax.imshow(np.isnan(img), origin="lower", extent=ext, cmap="Blues", vmin=0, vmax=4, alpha=0.5)
    ax.imshow(np.ma.masked_invalid(img), origin="lower", extent=ext, cmap="magma_r", vmin=0, vmax=254)
    ax.set_title(title, fontsize=9)
    ax.set_aspect("equal")


def _draw_snapshot(fig: Figure, row: int, nrows: int, snap: dict[str, Any], goal_xy: Any) -> None:
    p, m, gp, st = snap["plan"], snap["map"], snap["gp"], snap["state"]
    robot = np.array([st.pose.x, st.pose.y])
    for col, (cm, name) in enumerate(((m.global_, "global (inflated)"), (m.local, "local"))):
        ax = fig.add_subplot(nrows, 2, 2 * row + col + 1)
        _show_costmap(ax, cm, f"t={snap['t']:.1f}s {name}: TEB {p.status} {p.reason}")
        if gp is not None and gp.path is not None:
            ax.plot(gp.path[:, 0], gp.path[:, 1], "c-", lw=1.2, label="A*")
        for c in p.candidates:
            ax.plot(c.band[:, 0], c.band[:, 1], "-", color="lime" if c.feasible else "red", lw=0.8)
        if len(p.trajectory) > 1:
            ax.plot(p.trajectory[:, 0], p.trajectory[:, 1], "g-", lw=2)
        ax.plot(*p.local_goal[:2], "y*", ms=10)
        ax.plot(*robot, "bo", ms=5)
        ax.plot(*goal_xy, "m*", ms=12)
        if col == 1:
            r = 9.0
            ax.set_xlim(robot[0] - r, robot[0] + r)
            ax.set_ylim(robot[1] - r, robot[1] + r)
        else:
            lo = np.minimum(robot, goal_xy) - 6
            hi = np.maximum(robot, goal_xy) + 6
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("world")
    ap.add_argument("goal")
    ap.add_argument("--run", type=int, default=0, help="run index (seed = run_seed(base, world, goal, run))")
    ap.add_argument("--base-seed", type=int, default=0)
    ap.add_argument("--seed", type=int, default=None, help="explicit seed (overrides --run)")
    ap.add_argument("--param", action="append", default=[], help="dotted key=value (JSON value)")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    seed = args.seed if args.seed is not None else run_seed(args.base_seed, args.world, args.goal, args.run)
    params = {}
    for kv in args.param:
        k, v = kv.split("=", 1)
        try:
            params[k] = json.loads(v)
        except json.JSONDecodeError:
            params[k] = v
    out = Path(args.out or f"out/diagnose/{args.config}_{args.world}_{args.goal}_{seed}")
    out.mkdir(parents=True, exist_ok=True)
    rec = Recorder()
    spec = EpisodeSpec(args.config, args.world, args.goal, args.run, seed)
    world = load_world(args.world)
    res = run_episode(
        spec, protocol=Protocol(), world=world, hooks=EpisodeHooks(params=params, on_runner=rec.attach)
    )
    head = (
        f"{args.config} {args.world} {args.goal} seed={seed} params={params}\n"
        f"outcome={res.outcome} success={res.success} reason={res.reason!r} t_end={res.t_end} "
        f"final_dist={res.final_distance} path={res.path_length} ref={res.reference_length} "
        f"spl={res.spl} dr={res.dr} wall={res.wall}\n"
        f"counts={rec.counts}\nstage_errors={res.stage_errors}\n"
    )
    (out / "log.txt").write_text(head + "\n".join(rec.lines) + "\n")
    print(head)
    print("\n".join(rec.lines[-25:]))
    traj = np.array([[r[1], r[2]] for r in res.trajectory]) if res.trajectory else np.zeros((0, 2))
    fig = Figure(figsize=(10, 8), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw_world(
        ax, world, only_goals=[args.goal], trajectories=[Trajectory(traj, goal=args.goal)], legend=False
    )
    gp = rec.last.get("global_plan")
    if gp is not None and gp.path is not None:
        ax.plot(gp.path[:, 0], gp.path[:, 1], "c-", lw=1.5)
    ax.set_title(
        f"{args.config} {args.world} {args.goal} seed {seed}: {res.outcome} {res.reason}", fontsize=10
    )
    fig.savefig(out / "top.png", dpi=110)
    snaps = [*rec.snaps, rec.last["local"]] if "local" in rec.last else rec.snaps
    if snaps:
        fig = Figure(figsize=(12, 6 * len(snaps)), layout="constrained")
        FigureCanvasAgg(fig)
        for i, snap in enumerate(snaps):
            _draw_snapshot(fig, i, len(snaps), snap, np.asarray(res.goal_xy))
        fig.savefig(out / "costmaps.png", dpi=90)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
