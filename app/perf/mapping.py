"""Full mapping update (CSF + elevation map + costmaps) on a 128 x 512 LiDAR scan, at 0.5 m and 0.15 m.

Targets: median <= 25 ms at 0.5 m (real-params) and <= 60 ms at 0.15 m (sim-tuned). The scans
come from the built-in simulator when ``stack.sim`` is importable (a short straight drive in one world),
otherwise from a synthetic 128 x 512 dome scan of a rolling heightfield with boxes; the output says which.
``--vegetation`` times the update with the traversable-vegetation classifier on; with the shared data
folder present, the classifier's confusion on the real RELLIS-3D scan and image's grass, bush and tree
points is reported too (``app.perf._rellis_vegetation``).
``--camera`` times the simulator's monocular clouds instead (stand-in depth, STCD metric points, the depth
view attached as the perception stage does); ``--fusion`` picks ``mapping.elevation.fusion``.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from app.perf._timing import median
from stack.core.messages import PointCloud
from stack.core.transforms import Pose3D, transform_points
from stack.mapping import CostmapConfig, ElevationMapConfig, MappingPipeline

#: the shared data folder beside the checkout (as ``perf csf``'s)
DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"

PRESETS = Path(__file__).resolve().parents[2] / "settings" / "presets"
CASES = {"0.5": "real-params", "0.15": "sim-tuned"}
TARGETS_MS = {"0.5": 25.0, "0.15": 60.0}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--repeats", type=int, default=30, help="timed updates per resolution")
    parser.add_argument("--scans", type=int, default=10, help="scans along the drive (cycled)")
    parser.add_argument("--source", choices=["auto", "sim", "synthetic"], default="auto")
    parser.add_argument("--world", default="medium", help="simulator world for --source sim/auto")
    parser.add_argument(
        "--vegetation",
        action="store_true",
        help="with traversable vegetation on (mapping.costmap.vegetation_cost 100)",
    )
    parser.add_argument("--data", type=Path, default=DATA, help="the shared data folder (RELLIS-3D)")
    parser.add_argument(
        "--slope-cost",
        action="store_true",
        help="with the costmap's slope term on (mapping.costmap.slope_cost)",
    )
    parser.add_argument(
        "--adaptive",
        action="store_true",
        help="with the terrain-adaptive cloth and the footprint check's recovery on (ground.csf.adaptive, "
        "ground.csf.footprint_check=recover)",
    )
    parser.add_argument(
        "--fusion",
        choices=["overwrite", "gaussian"],
        default="overwrite",
        help="mapping.elevation.fusion of both presets",
    )
    parser.add_argument(
        "--camera", action="store_true", help="monocular clouds from the simulator's camera (needs stack.sim)"
    )


def _sim_scans(world: str, count: int) -> list[tuple[PointCloud, Pose3D]]:
    from stack.sim import Simulator
    from stack.worlds import load_world

    sim = Simulator(load_world(world), seed=0)
    out = []
    for _ in range(count):
        scan = sim.lidar_scan()
        pts = transform_points(scan.sensor_pose.matrix(), scan.points).astype(np.float32)
        origin = scan.sensor_pose.matrix()[:3, 3]
        out.append((PointCloud(t=sim.t, frame="odom", points=pts, sensor_origin=origin), sim.state.pose))
        for _ in range(5):
            sim.step(1.0, 0.0, 0.02)  # 0.1 m between scans
    return out


def _camera_clouds(world: str, count: int) -> list[tuple[PointCloud, Pose3D]]:
    """Monocular clouds along a short drive: stand-in depth, STCD points, the depth view attached."""
    from stack.core.messages import DepthView
    from stack.perception import MonoPerception, MonoPerceptionConfig, SimulatedDepthModel, stcd_points
    from stack.sim import Simulator
    from stack.worlds import load_world

    sim = Simulator(load_world(world), seed=0)
    mono = MonoPerception(MonoPerceptionConfig(), SimulatedDepthModel())
    out = []
    for _ in range(count):
        frame = sim.camera_frame()
        T = sim.T_odom_base @ sim.T_base_camera
        cloud = mono.process(frame, stcd_points(frame), T)
        if mono.last_depth is not None:
            cloud = cloud.with_depth_view(DepthView(mono.last_depth, frame.intrinsics, T))
            out.append((cloud, sim.state.pose))
        for _ in range(5):
            sim.step(1.0, 0.0, 0.02)
    if not out:
        raise RuntimeError(f"no camera cloud from the {world} world")
    return out


def _terrain(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return 0.4 * np.sin(x / 6.0) * np.cos(y / 9.0) + 0.02 * x


def _synthetic_scans(count: int) -> list[tuple[PointCloud, Pose3D]]:
    """128 x 512 dome (elevations -65..25 deg) over a heightfield with 1 m boxes (first hits, ray march)."""
    rng = np.random.default_rng(0)
    az = np.linspace(-np.pi, np.pi, 512, endpoint=False)
    el = np.radians(np.linspace(-65.0, 25.0, 128))
    a, e = np.meshgrid(az, el)
    dirs = np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], axis=-1).reshape(-1, 3)
    boxes = np.round(rng.uniform(-12.0, 12.0, size=(25, 2)))
    box_grid = np.zeros((60, 60), bool)  # 0.5 m occupancy of the boxes (1 x 1 m footprints) over +-15 m
    for bx, by in boxes:
        box_grid[
            int((by + 15) * 2) - 1 : int((by + 15) * 2) + 1, int((bx + 15) * 2) - 1 : int((bx + 15) * 2) + 1
        ] = 1
    r = np.linspace(0.5, 40.0, 320)[None, :, None]
    out = []
    for k in range(count):
        x0 = 0.1 * k
        origin = np.array([x0, 0.0, float(_terrain(np.array(x0), np.array(0.0))) + 1.0])
        chunks = []
        for d in np.array_split(dirs, 16):
            p = origin + d[:, None, :] * r  # (M, 320, 3)
            z = _terrain(p[..., 0], p[..., 1])
            gi = np.clip(((p[..., 1] + 15.0) * 2.0).astype(int), 0, 59)
            gj = np.clip(((p[..., 0] + 15.0) * 2.0).astype(int), 0, 59)
            in_box = box_grid[gi, gj] & (np.abs(p[..., 0]) < 15.0) & (np.abs(p[..., 1]) < 15.0)
            hit = (p[..., 2] <= z) | (in_box & (p[..., 2] <= z + 1.0))
            first = hit.argmax(axis=1)
            found = hit.any(axis=1)
            chunks.append(p[np.flatnonzero(found), first[found]])
        pts = np.concatenate(chunks)
        pts += rng.normal(0.0, 0.01, size=pts.shape)
        cloud = PointCloud(t=0.1 * k, frame="odom", points=pts.astype(np.float32), sensor_origin=origin)
        out.append((cloud, Pose3D(*origin)))
    return out


@dataclass
class _Scans:
    frames: list[tuple[PointCloud, Pose3D]]
    source: str


def _scans(args: argparse.Namespace) -> _Scans:
    if args.camera:
        return _Scans(_camera_clouds(args.world, args.scans), f"simulator camera clouds ({args.world} world)")
    if args.source in ("auto", "sim"):
        try:
            return _Scans(_sim_scans(args.world, args.scans), f"simulator ({args.world} world)")
        except ImportError:
            if args.source == "sim":
                raise
    return _Scans(_synthetic_scans(args.scans), "synthetic 128 x 512 dome scan")


def _stand_in_filter(points: np.ndarray, config: object, *, warm_start: object = None):
    """Used only when stack.ground is missing: height above the lowest point of each 2 m cell."""
    k = np.floor(points[:, :2] / 2.0).astype(np.int64)
    _, inv = np.unique(k[:, 0] * 100003 + k[:, 1], return_inverse=True)
    low = np.full(inv.max() + 1, np.inf, np.float32)
    np.minimum.at(low, inv, points[:, 2])
    h = points[:, 2] - low[inv]

    @dataclass
    class _R:
        height_above_cloth: np.ndarray
        ground_mask: np.ndarray
        cloth: object = None

    return _R(h, h < 0.05)


def _pipeline(
    preset: str,
    *,
    slope_cost: bool = False,
    adaptive: bool = False,
    vegetation: bool = False,
    fusion: str = "overwrite",
) -> tuple[MappingPipeline, str]:
    cfg = yaml.safe_load((PRESETS / f"{preset}.yaml").read_text())
    elevation = ElevationMapConfig(**{**cfg["mapping"]["elevation"], "fusion": fusion})
    extra: dict = {"slope_cost": True} if slope_cost else {}
    if vegetation:
        extra["vegetation_cost"] = 100
    costmap = CostmapConfig(**{**cfg["mapping"]["costmap"], **extra})
    try:
        from stack.ground import CSFConfig
    except ImportError:
        return MappingPipeline(
            elevation, costmap, None, ground_filter=_stand_in_filter
        ), "stand-in (no stack.ground)"
    csf = {**cfg["ground"]["csf"], **({"adaptive": True, "footprint_check": "recover"} if adaptive else {})}
    return MappingPipeline(elevation, costmap, CSFConfig(**csf)), "stack.ground CSF" + (
        " (adaptive)" if adaptive else ""
    )


def run(args: argparse.Namespace) -> dict:
    scans = _scans(args)
    result: dict = {
        "source": scans.source,
        "points_per_scan": int(median([len(c.points) for c, _ in scans.frames])),
        "repeats": args.repeats,
        "slope_cost": bool(args.slope_cost),
        "adaptive": bool(args.adaptive),
        "vegetation": bool(args.vegetation),
        "fusion": args.fusion,
    }
    for res, preset in CASES.items():
        pipe, ground = _pipeline(
            preset,
            slope_cost=args.slope_cost,
            adaptive=args.adaptive,
            vegetation=args.vegetation,
            fusion=args.fusion,
        )
        timings: list[dict[str, float]] = []
        for k in range(args.repeats + 2):
            cloud, pose = scans.frames[k % len(scans.frames)]
            out = pipe.update(cloud, pose)
            if k >= 2:  # two warm-up updates
                timings.append(out.timings)
        result["ground_filter"] = ground
        result[f"mapping_ms_{res}"] = median([t["total"] for t in timings])
        for part in ("csf", "map", "costmap"):
            result[f"{part}_ms_{res}"] = median([t[part] for t in timings])
        result[f"target_ms_{res}"] = TARGETS_MS[res]
        result[f"preset_{res}"] = preset
        result[f"lethal_cells_{res}"] = int(np.count_nonzero(out.local.data == 254))
        check = out.ground_check
        result[f"ground_check_{res}"] = None if check is None else check.as_dict()
    rellis = Path(args.data) / "real" / "rellis3d"
    if rellis.is_dir():
        from app.perf._rellis_vegetation import rellis_vegetation

        result["rellis_vegetation"] = rellis_vegetation(rellis)
    else:
        result["rellis_vegetation_skipped"] = f"{rellis} not found"
    return result


def format_text(result: dict) -> str:
    lines = [
        f"mapping update (CSF + map + costmaps), {result['source']}, "
        f"{result['points_per_scan']} points/scan, ground filter: {result['ground_filter']}, "
        f"fusion: {result['fusion']}, median of {result['repeats']}"
        + (", vegetation on" if result.get("vegetation") else ""),
        f"{'resolution':>10} {'preset':>12} {'total ms':>9} {'csf':>7} {'map':>7} {'costmap':>8} "
        f"{'target':>7}",
    ]
    for res in CASES:
        total = result[f"mapping_ms_{res}"]
        ok = "ok" if total <= result[f"target_ms_{res}"] else "SLOW"
        lines.append(
            f"{res + ' m':>10} {result[f'preset_{res}']:>12} {total:9.1f} {result[f'csf_ms_{res}']:7.1f} "
            f"{result[f'map_ms_{res}']:7.1f} {result[f'costmap_ms_{res}']:8.1f} "
            f"{result[f'target_ms_{res}']:6.0f} {ok}"
        )
    if not math.isnan(result.get("mapping_ms_0.5", math.nan)) and result["ground_filter"].startswith(
        "stand-in"
    ):
        lines.append(
            "note: stack.ground is missing; csf column times a stand-in, not the cloth simulation filter"
        )
    if "rellis_vegetation" in result:
        from app.perf._rellis_vegetation import format_rellis

        lines += format_rellis(result["rellis_vegetation"])
    elif "rellis_vegetation_skipped" in result:
        lines.append(f"RELLIS-3D vegetation confusion skipped: {result['rellis_vegetation_skipped']}")
    return "\n".join(lines)
