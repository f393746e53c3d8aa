"""Planning: A* time for a 30 m plan on a 0.15 m grid in the medium and hard worlds (against scipy's plain
Dijkstra on the same 8-connected graph and the former pure-Python A*, side by side), the TEB cycle time
(homotopy classes on): a synthetic 3-class gap case and a closed loop in the simulator on the ground-truth
costmap, the MPPI cycle time at its default batch (2000 samples x 56 steps, footprint check on) in the same
closed loop, and, from a benchmark folder (``--bench``), the median local-planner CPU per episode."""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from app.perf._timing import median, time_ms


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--world", default="medium", help="world of the closed-loop TEB run (default medium)")
    parser.add_argument(
        "--astar-worlds", default="medium,hard", help="comma-separated worlds of the A* 30 m plan"
    )
    parser.add_argument("--preset", default="sim-tuned", help="preset for the TEB (sim-tuned: 3 classes)")
    parser.add_argument("--goal", default="20m", help="goal of the closed-loop TEB run (default 20m)")
    parser.add_argument("--cycles", type=int, default=200, help="max TEB cycles in the closed loop")
    parser.add_argument("--repeats", type=int, default=15, help="A* repetitions")
    parser.add_argument(
        "--bench",
        default=None,
        help="a benchmark folder (runs.jsonl): report the median local-planner CPU per episode per config",
    )


def run(args: argparse.Namespace) -> dict:
    from stack.config import load_preset
    from stack.planning import AStarPlanner, MPPIPlanner, TEBPlanner, inflated_costmap
    from stack.planning.local import inflation_law
    from stack.sim import Simulator
    from stack.worlds import load_world, rasterize_colliders

    cfg = load_preset(args.preset)
    astar = AStarPlanner(cfg.planning.astar)
    astar_rows = {
        name: _astar_world(name, astar, args.repeats) for name in args.astar_worlds.split(",") if name
    }
    world = load_world(args.world)
    occ = rasterize_colliders(world, 0.15)
    inflation = inflation_law(cfg)
    costmap = inflated_costmap(
        occ.occupied,
        0.15,
        occ.origin,
        inscribed_radius=inflation.inscribed_radius,
        inflation_radius=inflation.inflation_radius,
        cost_scaling_factor=inflation.cost_scaling_factor,
    )
    goal = (world.spec.goals[args.goal].x, world.spec.goals[args.goal].y)
    loop = {"astar": astar, "costmap": costmap, "goal": goal, "cycles": args.cycles}
    teb = _closed_loop(TEBPlanner(cfg.planning.teb, robot=cfg.robot), Simulator(world, seed=0), **loop)
    mppi = _closed_loop(
        MPPIPlanner(cfg.planning.mppi, robot=cfg.robot, inflation=inflation), Simulator(world, seed=0), **loop
    )
    t_ms, classes = teb["ms"], teb["classes"]
    synth_ms, synth_classes = _synthetic_three_classes(cfg.planning.teb)
    multi = [t for t, c in zip(t_ms, classes, strict=True) if c >= 2]
    first = astar_rows.get("medium") or next(iter(astar_rows.values()), {})
    return {
        "world": args.world,
        "preset": args.preset,
        "mppi_ms": median(mppi["ms"]),
        "mppi_p90_ms": float(np.percentile(mppi["ms"], 90)) if mppi["ms"] else float("nan"),
        "mppi_cycles": len(mppi["ms"]),
        "mppi_footprint_checks": median(mppi["checks"]),
        "mppi_reached": mppi["statuses"].get("goal_reached", 0) > 0,
        "mppi_collision": mppi["collision"],
        "mppi_final_dist_m": mppi["final_dist_m"],
        "mppi_statuses": mppi["statuses"],
        "bench_cpu": _bench_cpu(args.bench) if args.bench else {},
        "astar_ms": first.get("astar_ms", float("nan")),
        "astar_worlds": astar_rows,
        "teb_ms": median(t_ms),
        "teb_p90_ms": float(np.percentile(t_ms, 90)) if t_ms else float("nan"),
        "teb_ms_multi_class": median(multi),
        "teb_cycles": len(t_ms),
        "classes": float(np.mean(classes)) if classes else 0.0,
        "classes_max": int(max(classes)) if classes else 0,
        "teb_ms_synthetic_gap": synth_ms,
        "classes_synthetic_gap": synth_classes,
        "goal": args.goal,
        "reached": teb["statuses"].get("goal_reached", 0) > 0,
        "collision": teb["collision"],
        "final_dist_m": teb["final_dist_m"],
        "statuses": teb["statuses"],
    }


def _closed_loop(planner, sim, *, astar, costmap, goal: tuple[float, float], cycles: int) -> dict:
    """Drive ``planner`` at 12 Hz in ``sim`` towards ``goal`` on ``costmap``: cycle times (ms), TEB classes,
    MPPI footprint checks, statuses, collision and the final distance."""
    st, plan, dt = sim.state, None, 1.0 / 12.0
    out: dict = {"ms": [], "classes": [], "checks": [], "statuses": {}}
    from stack.planning.local import GoalChecker

    checker = GoalChecker()  # the check the local planner stage makes before each planner cycle
    for _ in range(cycles):
        xy = (st.pose.x, st.pose.y)
        if checker.reached(st, goal):
            out["statuses"]["goal_reached"] = 1
            break
        if astar.needs_replan(plan, costmap, sim.t, goal, xy):
            plan = astar.plan(costmap, xy, goal) or plan
        t0 = time.perf_counter()
        local = planner.step(st, plan.path, costmap, t=sim.t)
        out["ms"].append((time.perf_counter() - t0) * 1000.0)
        out["classes"].append(len(local.candidates))
        out["checks"].append(getattr(planner, "footprint_checks", 0))
        key = local.reason or local.status
        out["statuses"][key] = out["statuses"].get(key, 0) + 1
        st = sim.step(local.cmd.v, local.cmd.omega, dt)
        if sim.collision is not None:
            break
    out["collision"] = sim.collision is not None
    out["final_dist_m"] = math.dist((st.pose.x, st.pose.y), goal)
    return out


def _bench_cpu(folder: str) -> dict[str, dict[str, float]]:
    """Per configuration: episodes and the median local-planner / whole-episode CPU seconds of each episode
    in ``folder``/runs.jsonl (the benchmark times each stage's step in its own thread)."""
    import json
    from pathlib import Path

    rows: dict[str, dict[str, list[float]]] = {}
    for line in (Path(folder) / "runs.jsonl").read_text().splitlines():
        if not line.strip():
            continue
        r = json.loads(line)
        wall = r.get("wall") or {}
        acc = rows.setdefault(r["label"], {"local_planner_s": [], "cpu_s": []})
        for key in acc:
            if key in wall:
                acc[key].append(float(wall[key]))
    return {
        label: {"episodes": len(v["cpu_s"]), **{k: median(x) for k, x in v.items()}}
        for label, v in rows.items()
    }


def _reference_graph(cost: np.ndarray) -> csr_matrix:
    """The 8-connected graph of ``cost`` (entry cost, x sqrt(2) diagonally, no corner cutting) as COO
    triplets, built independently of the planner's search."""
    ny, nx = cost.shape
    idx = np.arange(ny * nx).reshape(ny, nx)
    fin = np.isfinite(cost)
    rows, cols, vals = [], [], []
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if not (di or dj):
                continue
            si = slice(max(0, -di), ny - max(0, di))
            sj = slice(max(0, -dj), nx - max(0, dj))
            ti = slice(max(0, di), ny - max(0, -di))
            tj = slice(max(0, dj), nx - max(0, -dj))
            ok = fin[ti, tj].copy()
            if di and dj:
                ok &= fin[ti, sj] & fin[si, tj]
            rows.append(idx[si, sj][ok])
            cols.append(idx[ti, tj][ok])
            vals.append(cost[ti, tj][ok] * (math.sqrt(2.0) if di and dj else 1.0))
    return csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(ny * nx, ny * nx)
    )


def _astar_world(name: str, astar, repeats: int) -> dict:
    """Planner (``plan``), its grid search and scipy's Dijkstra on the whole grid."""
    from stack.planning import astar_grid, inflated_costmap, step_costs
    from stack.worlds import load_world, rasterize_colliders

    world = load_world(name)
    occ = rasterize_colliders(world, 0.15)
    costmap = inflated_costmap(occ.occupied, 0.15, occ.origin)
    g30 = world.spec.goals["30m"]
    goal = (g30.x, g30.y)
    plan = astar.plan(costmap, (0.0, 0.0), goal)
    plan_ms = time_ms(lambda: astar.plan(costmap, (0.0, 0.0), goal), repeats=repeats)
    cost = step_costs(costmap, astar.config)
    s = tuple(int(v) for v in costmap.world_to_cell(np.array([0.0, 0.0]))[0])
    g = tuple(int(v) for v in costmap.world_to_cell(np.array(goal))[0])
    margin = astar.config.search_margin / costmap.resolution
    search_ms = time_ms(lambda: astar_grid(cost, s, g, search_margin_cells=margin), repeats=repeats)
    _, total, settled = astar_grid(cost, s, g, search_margin_cells=margin)
    ref = [math.inf]
    nx = cost.shape[1]

    def reference() -> None:
        d = dijkstra(_reference_graph(cost), directed=True, indices=s[0] * nx + s[1])
        ref[0] = float(d[g[0] * nx + g[1]])

    ref_ms = time_ms(reference, repeats=max(3, repeats // 3), warmup=1)
    return {
        "astar_ms": median(plan_ms),
        "search_ms": median(search_ms),
        "reference_ms": median(ref_ms),
        "cost_ratio": total / ref[0],
        "settled": settled,
        "plan_length_m": plan.length if plan else float("nan"),
        "grid": list(costmap.shape),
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
    lines = [f"planning perf ({r['world']}, {r['preset']})"]
    for name, a in r["astar_worlds"].items():
        lines += [
            f"  A* 30 m plan, {name}, 0.15 m grid {a['grid']}: {a['astar_ms']:.1f} ms median"
            " (target <= 20 ms),"
            f" search {a['search_ms']:.1f} ms, {a['settled']} cells settled, path {a['plan_length_m']:.1f} m",
            f"    vs scipy Dijkstra on the whole graph: {a['reference_ms']:.1f} ms"
            f" (x{a['reference_ms'] / a['search_ms']:.1f} the search's time),"
            f" cost ratio {a['cost_ratio']:.6f}",
        ]
    lines += [
        f"  MPPI cycle (closed loop, {r['world']}, 2000 x 56, footprint on): {r['mppi_ms']:.1f} ms median,"
        f" p90 {r['mppi_p90_ms']:.1f} ms (target <= 50 ms) over {r['mppi_cycles']} cycles,"
        f" {r['mppi_footprint_checks']:.0f} footprint checks median; reached={r['mppi_reached']}"
        f" collision={r['mppi_collision']} final distance {r['mppi_final_dist_m']:.2f} m,"
        f" statuses {r['mppi_statuses']}",
        f"  TEB cycle (closed loop, {r['world']}): {r['teb_ms']:.1f} ms median, p90 {r['teb_p90_ms']:.1f} ms"
        f" (target <= 50 ms); with >= 2 classes {r['teb_ms_multi_class']:.1f} ms",
        f"  synthetic gap (two discs, 6 m lookahead): {r['teb_ms_synthetic_gap']:.1f} ms median with"
        f" {r['classes_synthetic_gap']} classes (target <= 50 ms)",
        f"  classes explored: mean {r['classes']:.2f}, max {r['classes_max']} over {r['teb_cycles']} cycles",
        f"  closed loop to {r['goal']}: reached={r['reached']} collision={r['collision']}"
        f" final distance {r['final_dist_m']:.2f} m, statuses {r['statuses']}",
    ]
    for label, c in r["bench_cpu"].items():
        lines.append(
            f"  benchmark {label}: local planner {c['local_planner_s']:.1f} s CPU median per episode"
            f" (episode {c['cpu_s']:.1f} s) over {c['episodes']} episodes"
        )
    return "\n".join(lines)
