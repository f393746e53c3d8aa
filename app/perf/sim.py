"""Simulator speed: world build, one 128 x 512 LiDAR scan, one 640 x 360 RGB + depth + label frame.

Targets on the 2-core development machines (medium world): scan <= 20 ms, frame <= 50 ms, build <= 3 s.
The top-level keys are the medium world's medians; ``worlds`` holds every world's.
"""

from __future__ import annotations

import argparse
import time

from app.perf._timing import median, time_ms
from stack.sim import Simulator
from stack.worlds import load_world

TARGETS = {"lidar_scan_ms": 20.0, "camera_frame_ms": 50.0, "world_build_s": 3.0}
REFERENCE_WORLD = "medium"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--repeats", type=int, default=20, help="timed runs per measurement (>= 20 for the report)"
    )
    parser.add_argument(
        "--worlds",
        default="easy,medium,hard",
        help="comma-separated world names or paths (medium is the target)",
    )


def _build_seconds(name: str, repeats: int) -> float:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        Simulator(load_world(name))
        out.append(time.perf_counter() - t0)
    return median(out)


def _timed_sensor(sim: Simulator, render, repeats: int) -> tuple[list[float], list[float]]:
    """Wall and process-CPU milliseconds of ``render()`` at ``repeats`` successive poses (the robot moves,
    untimed, in between). CPU time sums the ray-casting threads; it is the steadier figure on a busy host."""
    sim.reset()
    for _ in range(2):
        render()
    wall, cpu = [], []
    for _ in range(repeats):
        sim.step(1.0, 0.1, 0.1)
        c0, t0 = time.process_time(), time.perf_counter()
        render()
        wall.append((time.perf_counter() - t0) * 1000.0)
        cpu.append((time.process_time() - c0) * 1000.0)
    return wall, cpu


def _world(name: str, repeats: int) -> dict:
    sim = Simulator(load_world(name))
    lidar, lidar_cpu = _timed_sensor(sim, sim.lidar_scan, repeats)
    points = len(sim.lidar_scan().points)
    camera, camera_cpu = _timed_sensor(sim, sim.camera_frame, repeats)
    sim.reset()
    steps = time_ms(lambda: sim.step(1.0, 0.1, 0.1), repeats=repeats)
    return {
        "lidar_scan_ms": median(lidar),
        "camera_frame_ms": median(camera),
        "world_build_s": _build_seconds(name, repeats),
        "lidar_scan_cpu_ms": median(lidar_cpu),
        "camera_frame_cpu_ms": median(camera_cpu),
        "robot_step_ms": median(steps),
        "lidar_points": points,
        "triangles": sim.scene.n_triangles,
        "repeats": repeats,
    }


def run(args: argparse.Namespace) -> dict:
    names = [n.strip() for n in args.worlds.split(",") if n.strip()]
    worlds = {name: _world(name, args.repeats) for name in names}
    ref = worlds.get(REFERENCE_WORLD) or next(iter(worlds.values()))
    result = {key: ref[key] for key in TARGETS}
    result["reference_world"] = REFERENCE_WORLD if REFERENCE_WORLD in worlds else names[0]
    result["targets"] = TARGETS
    result["worlds"] = worlds
    return result


def format_text(result: dict) -> str:
    lines = [f"simulator (medians; targets on the {result['reference_world']} world; cpu = process CPU time)"]
    lines.append(
        f"{'world':>8} {'lidar ms':>9} {'(cpu)':>6} {'camera ms':>10} {'(cpu)':>6} {'build s':>8} "
        f"{'step ms':>8} {'points':>7} {'tris':>7}"
    )
    for name, w in result["worlds"].items():
        lines.append(
            f"{name:>8} {w['lidar_scan_ms']:9.1f} {w['lidar_scan_cpu_ms']:6.1f} {w['camera_frame_ms']:10.1f} "
            f"{w['camera_frame_cpu_ms']:6.1f} {w['world_build_s']:8.3f} {w['robot_step_ms']:8.2f} "
            f"{w['lidar_points']:7d} {w['triangles']:7d}"
        )
    for key, target in result["targets"].items():
        value = result[key]
        lines.append(f"{key}: {value:.3f} (target <= {target:g}: {'ok' if value <= target else 'MISSED'})")
    return "\n".join(lines)
