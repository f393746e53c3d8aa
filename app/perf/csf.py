"""CSF: our cloth simulation filter against the authors' (cloth-simulation-filter) on four data sets.

Both run on the same clouds at the same parameters (the presets' ``ground.csf``). LiDAR clouds (simulated
worlds, RELLIS-3D, KITTI) are cropped to the 30 m map square around the sensor, as the mapping does; the
ISPRS airborne samples are used whole. Ground truth: sim label TERRAIN (grass, rocks and all else are
non-ground); RELLIS ground-like classes {1, 3, 10, 23, 31, 33}, void points left out; ISPRS: a point is
ground when its xyz is in the sample's ground file. The reference runs single-threaded by default (its
OpenMP spring loop races, and two threads on a busy 2-core machine are slower than one).

JSON: ``{"real-params": {SET: {...}}, "sim-tuned": {...}, "skipped": [...], "settings": {...}}`` with SET in
sim, rellis3d, isprs, kitti and per set: ``clouds``, ``points`` (median), ``agreement`` (pooled over points),
``ours_ms`` / ``reference_ms`` (median over clouds of each cloud's median, back-to-back calls in two rounds),
``speedup`` (median over clouds of reference / ours), ``speedup_interleaved`` (the same with the two
implementations' calls alternating one by one, so each starts on the other's caches; null for ISPRS, whose
reference takes seconds), ``ours_total_error`` / ``reference_total_error`` (null without labels), ISPRS also
``ours_type1`` / ``ours_type2`` / ``reference_type1`` / ``reference_type2``; sim also the warm start
(``cold_iterations``, ``warm_iterations``, ``warm_ms``, ``warm_agreement``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from app.perf._pcd import read_pcd
from app.perf._timing import median, time_ms
from stack.ground import CSFConfig, cloth_simulation_filter

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT.parent / "shared" / "data"
PRESETS = ("real-params", "sim-tuned")
SETS = ("sim", "rellis3d", "isprs", "kitti")
RELLIS_GROUND = (1, 3, 10, 23, 31, 33)


@dataclass
class Cloud:
    """One benchmark cloud: points (N, 3) float32, ground truth (N,) bool or None, labelled (N,) bool."""

    name: str
    points: np.ndarray
    truth: np.ndarray | None = None
    labelled: np.ndarray | None = None
    sequence: str | None = None  # consecutive scans of one drive share a sequence (warm start)
    heavy: bool = False  # airborne samples: the reference needs seconds, so fewer timed runs


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--repeats", type=int, default=5, help="timed runs per cloud, implementation and round"
    )
    parser.add_argument(
        "--big-repeats", type=int, default=1, help="timed runs per ISPRS sample (seconds each)"
    )
    parser.add_argument("--scans-per-world", type=int, default=7, help="simulated scans per world (3 worlds)")
    parser.add_argument("--crop", type=float, default=30.0, help="side of the square kept around a LiDAR (m)")
    parser.add_argument("--sets", default=",".join(SETS), help="comma-separated subset of " + ",".join(SETS))
    parser.add_argument("--presets", default=",".join(PRESETS), help="comma-separated presets")
    parser.add_argument("--data", type=Path, default=DATA, help="the shared data folder")
    parser.add_argument("--reference-threads", type=int, default=1, help="OMP_NUM_THREADS for the reference")


def run(args: argparse.Namespace) -> dict:
    skipped: list[str] = []
    csf_module = _import_reference(args.reference_threads)
    clouds = {name: _load(name, args, skipped) for name in args.sets.split(",")}
    cloth_simulation_filter(np.random.default_rng(0).uniform(0, 5, (500, 3)), CSFConfig())  # compile
    settings = {"repeats": args.repeats, "crop_m": args.crop, "reference_threads": args.reference_threads}
    result: dict = {"skipped": skipped, "settings": settings}
    for preset in args.presets.split(","):
        config = _preset(preset)
        result["settings"][preset] = config.model_dump(include={"cloth_resolution", "rigidness", "time_step"})
        result[preset] = {
            name: _evaluate(csf_module, cs, config, args.repeats, args.big_repeats)
            for name, cs in clouds.items()
            if cs
        }
    return result


def _preset(name: str) -> CSFConfig:
    data = yaml.safe_load((ROOT / "settings" / "presets" / f"{name}.yaml").read_text())
    return CSFConfig(**data["ground"]["csf"])


def _evaluate(csf_module, clouds: list[Cloud], config: CSFConfig, repeats: int, big_repeats: int) -> dict:
    ours_ms, ref_ms, ratios, interleaved, points = [], [], [], [], []
    agree = n_all = 0
    counts = {
        "ours": np.zeros(4),
        "reference": np.zeros(4),
    }  # ground kept, ground lost, other kept, other taken
    warm_stats: dict[str, list[float]] = {"cold": [], "warm": [], "warm_ms": [], "agree": []}
    previous: dict[str, object] = {}
    for cloud in clouds:
        pts64 = np.ascontiguousarray(cloud.points, dtype=np.float64)
        runs = big_repeats if cloud.heavy else repeats
        timing = _timed_pair(
            lambda c=cloud: cloth_simulation_filter(c.points, config),
            lambda p=pts64: _reference(csf_module, p, config),
            runs,
            interleave=not cloud.heavy,
        )
        ours, ref = timing.ours_result, timing.reference_result
        ours_ms.append(timing.ours_ms)
        ref_ms.append(timing.reference_ms)
        ratios.append(timing.reference_ms / timing.ours_ms)
        if timing.interleaved_ratio is not None:
            interleaved.append(timing.interleaved_ratio)
        points.append(len(cloud.points))
        agree += int(np.sum(ours.ground_mask == ref))
        n_all += len(ref)
        if cloud.truth is not None:
            for key, pred in (("ours", ours.ground_mask), ("reference", ref)):
                t, m = cloud.truth[cloud.labelled], pred[cloud.labelled]
                counts[key] += [np.sum(t & m), np.sum(t & ~m), np.sum(~t & ~m), np.sum(~t & m)]
        if cloud.sequence is not None:
            warm_cfg = config.model_copy(update={"warm_start": True})
            prev = previous.get(cloud.sequence)
            if prev is not None:
                warm = cloth_simulation_filter(cloud.points, warm_cfg, warm_start=prev)
                warm_stats["cold"].append(ours.iterations_run)
                warm_stats["warm"].append(warm.iterations_run)
                warm_stats["agree"].append(float(np.mean(warm.ground_mask == ref)))
                fn = lambda c=cloud, p=prev, w=warm_cfg: cloth_simulation_filter(c.points, w, warm_start=p)  # noqa: E731
                warm_stats["warm_ms"].append(median(time_ms(fn, repeats=repeats, warmup=0)))
            previous[cloud.sequence] = ours.cloth
    out = {
        "clouds": len(clouds),
        "points": int(np.median(points)),
        "agreement": agree / n_all,
        "ours_ms": median(ours_ms),
        "reference_ms": median(ref_ms),
        "speedup": median(ratios),
        "speedup_interleaved": median(interleaved) if interleaved else None,
        "ours_total_error": None,
        "reference_total_error": None,
    }
    for key in ("ours", "reference"):
        gk, gl, ok, ot = counts[key]
        if gk + gl + ok + ot:
            out[f"{key}_total_error"] = float((gl + ot) / (gk + gl + ok + ot))
            out[f"{key}_type1"] = float(gl / max(gk + gl, 1))
            out[f"{key}_type2"] = float(ot / max(ok + ot, 1))
    if warm_stats["warm"]:
        out["cold_iterations"] = median(warm_stats["cold"])
        out["warm_iterations"] = median(warm_stats["warm"])
        out["warm_ms"] = median(warm_stats["warm_ms"])
        out["warm_agreement"] = float(np.mean(warm_stats["agree"]))
    return out


@dataclass
class Timing:
    """Medians of :func:`_timed_pair` (ms) and each implementation's last result."""

    ours_ms: float
    reference_ms: float
    interleaved_ratio: float | None
    ours_result: object
    reference_result: object


def _timed_pair(ours, reference, runs: int, *, interleave: bool = True) -> Timing:
    """Time both implementations: two rounds of ``runs`` back-to-back calls each, ours then the reference's.

    Back-to-back calls find their own data and code in the caches (the usual micro-benchmark); two rounds
    spread a slow spell of the shared machine over both. With ``interleave``, another ``runs`` calls of each
    alternate one by one, so that each starts where the other left the caches, as a stage beside others
    does; ``interleaved_ratio`` is their median reference / ours.
    """
    times: tuple[list[float], list[float]] = ([], [])
    outs: list[object] = [None, None]

    def call(k: int) -> float:
        t0 = time.perf_counter()
        outs[k] = (ours, reference)[k]()
        return (time.perf_counter() - t0) * 1000.0

    for _ in range(2):
        for k in (0, 1):
            times[k].extend(call(k) for _ in range(runs))
    ratio = None
    if interleave:
        pairs = [(call(0), call(1)) for _ in range(runs)]
        ratio = median([r / o for o, r in pairs])
    return Timing(median(times[0]), median(times[1]), ratio, outs[0], outs[1])


def _import_reference(threads: int):
    """Import the authors' package with its OpenMP thread count (read once, when its libgomp loads)."""
    previous = os.environ.get("OMP_NUM_THREADS")
    os.environ["OMP_NUM_THREADS"] = str(threads)
    try:
        import CSF
    finally:
        if previous is None:
            os.environ.pop("OMP_NUM_THREADS", None)
        else:
            os.environ["OMP_NUM_THREADS"] = previous
    return CSF


def _reference(csf_module, pts: np.ndarray, config: CSFConfig) -> np.ndarray:
    csf = csf_module.CSF()
    csf.params.bSloopSmooth = config.slope_smooth
    csf.params.cloth_resolution = config.cloth_resolution
    csf.params.rigidness = config.rigidness
    csf.params.time_step = config.time_step
    csf.params.class_threshold = config.class_threshold
    csf.params.interations = config.iterations
    csf.setPointCloud(pts)
    ground, non_ground = csf_module.VecInt(), csf_module.VecInt()
    with _silenced_stdout():  # the reference prints its progress with std::cout
        csf.do_filtering(ground, non_ground, exportCloth=False)
    mask = np.zeros(len(pts), dtype=bool)
    mask[np.asarray(ground, dtype=np.intp)] = True
    return mask


@contextmanager
def _silenced_stdout():
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def _crop(points: np.ndarray, centre: np.ndarray, side: float) -> np.ndarray:
    return (np.abs(points[:, 0] - centre[0]) < side / 2) & (np.abs(points[:, 1] - centre[1]) < side / 2)


def _load(name: str, args: argparse.Namespace, skipped: list[str]) -> list[Cloud]:
    real = args.data / "real"
    if name == "sim":
        return _load_sim(args, skipped)
    if not real.is_dir():
        skipped.append(f"{name}: {real} not found")
        return []
    if name == "rellis3d":
        raw = np.fromfile(real / "rellis3d" / "000104.bin", dtype=np.float32).reshape(-1, 4)
        labels = np.fromfile(real / "rellis3d" / "000104.label", dtype=np.uint32) & 0xFFFF
        keep = np.any(raw[:, :3] != 0, axis=1)
        keep &= _crop(raw, np.zeros(2), args.crop)
        cls = labels[keep]
        return [Cloud("rellis3d/000104", raw[keep, :3].copy(), np.isin(cls, RELLIS_GROUND), cls != 0)]
    if name == "kitti":
        raw = np.fromfile(real / "kitti_scan" / "000000.bin", dtype=np.float32).reshape(-1, 4)
        return [Cloud("kitti/000000", raw[_crop(raw, np.zeros(2), args.crop), :3].copy())]
    if name == "isprs":
        clouds = []
        for sample in ("11", "51", "52", "61"):
            full = read_pcd(real / "isprs_filtertest" / f"samp{sample}-utm.pcd")
            gnd = read_pcd(real / "isprs_filtertest" / f"samp{sample}-utm-ground.pcd")
            pts = np.column_stack([full["x"], full["y"], full["z"]])
            ground = np.column_stack([gnd["x"], gnd["y"], gnd["z"]])
            truth = np.isin(_rows(pts), _rows(ground))
            clouds.append(Cloud(f"isprs/samp{sample}", pts, truth, np.ones(len(pts), dtype=bool), heavy=True))
        return clouds
    raise ValueError(f"unknown data set {name!r} (choose from {', '.join(SETS)})")


def _rows(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    return a.view(np.dtype([("", a.dtype)] * a.shape[1])).ravel()


def _load_sim(args: argparse.Namespace, skipped: list[str]) -> list[Cloud]:
    try:
        from stack.core import SemanticClass, transform_points
        from stack.sim import Simulator
        from stack.worlds import list_worlds, load_world
    except ImportError as exc:  # the simulator is optional for this benchmark
        skipped.append(f"sim: stack.sim not importable ({exc})")
        return []
    clouds = []
    for world_name in sorted(list_worlds())[:3]:
        sim = Simulator(load_world(world_name), seed=0)
        sim.reset()
        for k in range(args.scans_per_world):
            for _ in range(10):  # 1 m between scans, gently turning
                sim.step(2.0, 0.15, 0.05)
            scan = sim.lidar_scan()
            pts = transform_points(scan.sensor_pose.matrix(), scan.points).astype(np.float32)
            keep = _crop(pts, np.asarray(scan.sensor_pose.matrix()[:2, 3]), args.crop)
            keep &= np.isfinite(pts).all(axis=1)
            truth = scan.labels[keep] == SemanticClass.TERRAIN
            clouds.append(
                Cloud(f"sim/{world_name}/{k}", pts[keep], truth, np.ones(int(keep.sum()), bool), world_name)
            )
    return clouds


def format_text(result: dict) -> str:
    lines = ["CSF: ours vs the authors' cloth-simulation-filter (same clouds, same parameters)"]
    s = result["settings"]
    lines.append(f"  LiDAR clouds cropped to {s['crop_m']:.0f} m squares; {s['repeats']} timed runs each, "
                 f"two rounds (alt.: calls alternating); "
                 f"reference on {s['reference_threads']} OpenMP thread(s)")  # fmt: skip
    head = (f"  {'data set':9s} {'clouds':>6s} {'points':>7s} {'agree':>7s} {'ours ms':>8s} {'ref ms':>8s} "
            f"{'speedup':>7s} {'alt.':>6s} {'err ours':>8s} {'err ref':>8s}")  # fmt: skip
    for preset in PRESETS:
        if preset not in result:
            continue
        cfg = s[preset]
        lines.append(f"{preset}: resolution {cfg['cloth_resolution']} m, rigidness {cfg['rigidness']}, "
                     f"time_step {cfg['time_step']}")  # fmt: skip
        lines.append(head)
        for name, r in result[preset].items():
            e_ours = "-" if r["ours_total_error"] is None else f"{100 * r['ours_total_error']:.2f}%"
            e_ref = "-" if r["reference_total_error"] is None else f"{100 * r['reference_total_error']:.2f}%"
            alt = "-" if r.get("speedup_interleaved") is None else f"{r['speedup_interleaved']:.1f}x"
            lines.append(
                f"  {name:9s} {r['clouds']:6d} {r['points']:7d} {100 * r['agreement']:6.2f}% "
                f"{r['ours_ms']:8.1f} {r['reference_ms']:8.1f} {r['speedup']:6.1f}x {alt:>6s} "
                f"{e_ours:>8s} {e_ref:>8s}"
            )
            if "ours_type1" in r and name == "isprs":
                t = {
                    k: 100 * r[k] for k in ("ours_type1", "ours_type2", "reference_type1", "reference_type2")
                }
                lines.append(
                    f"  {'':9s} type I / II: ours {t['ours_type1']:.2f}% / {t['ours_type2']:.2f}%, "
                    f"reference {t['reference_type1']:.2f}% / {t['reference_type2']:.2f}%"
                )
            if "warm_iterations" in r:
                lines.append(
                    f"  {'':9s} warm start (ours): iterations {r['cold_iterations']:.0f} -> "
                    f"{r['warm_iterations']:.0f}, {r['warm_ms']:.1f} ms, "
                    f"agreement {100 * r['warm_agreement']:.2f}%"
                )
    for item in result["skipped"]:
        lines.append(f"  skipped: {item}")
    return "\n".join(lines)
