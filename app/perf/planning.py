"""Planning: A* time for a 30 m plan on a 0.15 m grid and the TEB cycle time (homotopy classes on) in the
medium world, closed loop in the simulator on the ground-truth costmap."""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from app.perf._timing import median, time_ms


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--world", default="medium", help="world for both measurements (default medium)")
    parser.add_argument("--preset", default="sim-tuned", help="preset for the TEB (sim-tuned: 3 classes)")
    parser.add_argument("--goal", default="20m", help="goal of the closed-loop TEB run (default 20m)")
    parser.add_argument("--cycles", type=int, default=200, help="max TEB cycles in the closed loop")
    parser.add_argument("--repeats", type=int, default=15, help="A* repetitions")


def run(args: argparse.Namespace) -> dict:
    from stack.config import load_preset
    from stack.planning import AStarPlanner, TEBPlanner, inflated_costmap
    from stack.sim import Simulator
    from stack.worlds import load_world, rasterize_colliders

    world = load_world(args.world)
    occ = rasterize_colliders(world, 0.15)
    costmap = inflated_costmap(occ.occupied, 0.15, occ.origin)
    cfg = load_preset(args.preset)
    astar = AStarPlanner(cfg.planning.astar)
    g30 = world.spec.goals["30m"]
    plan30 = astar.plan(costmap, (0.0, 0.0), (g30.x, g30.y))
    a_ms = time_ms(lambda: astar.plan(costmap, (0.0, 0.0), (g30.x, g30.y)), repeats=args.repeats)

    teb = TEBPlanner(cfg.planning.teb)
    sim = Simulator(world, seed=0)
    g = world.spec.goals[args.goal]
    goal = (g.x, g.y)
    st, plan, dt = sim.state, None, 1.0 / 12.0
    t_ms, classes, statuses = [], [], {}
    for _ in range(args.cycles):
        xy = (st.pose.x, st.pose.y)
        if astar.needs_replan(plan, costmap, sim.t, goal, xy):
            plan = astar.plan(costmap, xy, goal) or plan
        t0 = time.perf_counter()
        out = teb.step(st, plan.path, costmap, t=sim.t)
        t_ms.append((time.perf_counter() - t0) * 1000.0)
        classes.append(len(out.candidates))
        key = out.reason or out.status
        statuses[key] = statuses.get(key, 0) + 1
        if out.status == "goal_reached":
            break
        st = sim.step(out.cmd.v, out.cmd.omega, dt)
        if sim.collision is not None:
            break
    synth_ms, synth_classes = _synthetic_three_classes(cfg.planning.teb)
    multi = [t for t, c in zip(t_ms, classes, strict=True) if c >= 2]
    return {
        "world": args.world,
        "preset": args.preset,
        "astar_ms": median(a_ms),
        "astar_plan_length_m": plan30.length if plan30 else float("nan"),
        "astar_expanded": plan30.expanded if plan30 else 0,
        "astar_grid": list(costmap.shape),
        "teb_ms": median(t_ms),
        "teb_p90_ms": float(np.percentile(t_ms, 90)) if t_ms else float("nan"),
        "teb_ms_multi_class": median(multi),
        "teb_cycles": len(t_ms),
        "classes": float(np.mean(classes)) if classes else 0.0,
        "classes_max": int(max(classes)) if classes else 0,
        "teb_ms_synthetic_gap": synth_ms,
        "classes_synthetic_gap": synth_classes,
        "goal": args.goal,
        "reached": statuses.get("goal_reached", 0) > 0,
        "collision": sim.collision is not None,
        "final_dist_m": math.dist((st.pose.x, st.pose.y), goal),
        "statuses": statuses,
    }


def _synthetic_three_classes(teb_cfg) -> tuple[float, int]:
    """Median cycle (ms) with every class busy: two discs with a gap 3 m ahead, 6 m lookahead."""
    from stack.core import LETHAL, Costmap, Pose3D, RobotState
    from stack.planning import TEBPlanner

    cfg = teb_cfg.model_copy(update={"max_global_plan_lookahead_dist": 6.0})
    n, res = 200, 0.1
    yy, xx = np.mgrid[0:n, 0:n]
    x, y = -10.0 + (xx + 0.5) * res, -10.0 + (yy + 0.5) * res
    data = np.zeros((n, n), dtype=np.uint8)
    for cy in (1.6, -1.6):
        data[(x - 3.0) ** 2 + (y - cy) ** 2 <= 0.16] = LETHAL
    cm = Costmap(t=0.0, frame="odom", data=data, resolution=res, origin=(-10.0, -10.0))
    path = np.stack([np.linspace(0.0, 9.0, 91), np.zeros(91)], axis=1)
    st = RobotState(t=0.0, pose=Pose3D(), v=1.0)
    teb = TEBPlanner(cfg)
    out = [None]

    def cycle() -> None:
        out[0] = teb.step(st, path, cm, t=0.0)

    ms = time_ms(cycle, repeats=20)
    return median(ms), len(out[0].candidates)


def format_text(result: dict) -> str:
    r = result
    return "\n".join(
        [
            f"planning perf ({r['world']}, {r['preset']})",
            f"  A* 30 m plan, 0.15 m grid {r['astar_grid']}: {r['astar_ms']:.1f} ms median"
            f" (target <= 20 ms), {r['astar_expanded']} cells expanded,"
            f" path {r['astar_plan_length_m']:.1f} m",
            f"  TEB cycle: {r['teb_ms']:.1f} ms median, p90 {r['teb_p90_ms']:.1f} ms (target <= 50 ms);"
            f" with >= 2 classes {r['teb_ms_multi_class']:.1f} ms",
            f"  synthetic gap (two discs, 6 m lookahead): {r['teb_ms_synthetic_gap']:.1f} ms median with"
            f" {r['classes_synthetic_gap']} classes",
            f"  classes explored: mean {r['classes']:.2f}, max {r['classes_max']}"
            f" over {r['teb_cycles']} cycles",
            f"  closed loop to {r['goal']}: reached={r['reached']} collision={r['collision']}"
            f" final distance {r['final_dist_m']:.2f} m, statuses {r['statuses']}",
        ]
    )
