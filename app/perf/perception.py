"""Perception: stand-in calibration, rescaled-depth AbsRel, phantom points with/without edge masking, timings.

Frames are rendered in the medium and hard worlds by the built-in simulator: short drives (frames every
0.5 s at 1 m/s) from random collision-free start poses. Frames whose camera looks into a wall of grass or an
obstacle (median depth < 1.5 m) are skipped and counted; the calibration of the stand-in is measured on the
rest (the sim's grass gives every pixel an independent random depth inside the volume, which no smooth
predictor can match).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from app.perf._timing import median, time_ms
from stack.core import CameraFrame, Pose2D, SemanticClass
from stack.perception import (
    MonoPerception,
    MonoPerceptionConfig,
    SimulatedDepthConfig,
    SimulatedDepthModel,
    stcd_points,
)
from stack.perception.mono import backproject, disparity_to_depth, oracle_metrics

#: Points higher than this above the terrain are "elevated" (the costmap's obstacle threshold) (m).
ELEVATED = 0.3
#: An elevated point farther than this from every visible obstacle surface lies in free space (m).
FREE_SPACE = 0.5


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quick", action="store_true", help="fewer frames and network repeats")
    parser.add_argument("--worlds", nargs="+", default=["medium", "hard"], help="worlds to render")
    parser.add_argument("--segments", type=int, default=5, help="drives per world")
    parser.add_argument("--frames", type=int, default=4, help="frames per drive")
    parser.add_argument("--no-network", action="store_true", help="skip the ViT-S CPU timings")
    parser.add_argument("--seed", type=int, default=0)


class _Fixed:
    """A depth model that returns a precomputed disparity (both pipelines see the same prediction)."""

    name = "standin"

    def __init__(self) -> None:
        self.disparity: np.ndarray | None = None

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        return self.disparity


def render_drives(world_name: str, segments: int, frames: int, seed: int) -> tuple[object, list, int]:
    """[(segment index, frame)] from ``segments`` short drives; returns (world, frames, skipped count)."""
    from stack.sim import Simulator
    from stack.worlds import load_world

    world = load_world(world_name)
    sim = Simulator(world, seed=seed)
    rng = np.random.default_rng(seed + 1)
    xmin, xmax, ymin, ymax = world.extent()
    out, skipped, seg, tries = [], 0, 0, 0
    while seg < segments and tries < 50 * segments:
        tries += 1
        start = Pose2D(
            rng.uniform(0.0, min(35.0, xmax - 5)), rng.uniform(ymin + 5, ymax - 5), rng.uniform(-np.pi, np.pi)
        )
        sim.reset(start=start)
        got = []
        for _ in range(frames):
            for _ in range(5):
                sim.step(1.0, 0.0, 0.1)
            if sim.collision is not None:
                break
            f = sim.camera_frame()
            fin = np.isfinite(f.depth)
            if fin.mean() < 0.3 or np.median(f.depth[fin]) < 1.5:
                skipped += 1
                continue
            got.append(f)
        if len(got) >= max(1, frames // 2):
            out.extend((seg, f) for f in got)
            seg += 1
    return world, out, skipped


def _surfaces(frame: CameraFrame) -> cKDTree:
    """KD-tree of the visible non-terrain surfaces (ground truth depth + labels) of a frame, odom frame."""
    lab = frame.labels
    keep = (lab != SemanticClass.NONE) & (lab != SemanticClass.TERRAIN)
    depth = np.where(keep, frame.depth, np.inf)
    pts, _ = backproject(depth, frame.intrinsics, frame.sensor_pose.matrix(), max_depth=30.0)
    return cKDTree(pts if len(pts) else np.zeros((1, 3)) + 1e9)


def _sharp_surfaces(frame: CameraFrame, sharp_disparity: np.ndarray, info: dict) -> cKDTree | None:
    """KD-tree of the non-terrain surfaces as the pipeline would see them WITHOUT the border blur: the
    stand-in's blur-free disparity (same drift, low-frequency error and noise) rescaled with the run's own
    (scale, shift). Distances to it separate blur phantoms from plain depth error."""
    if "scale" not in info:
        return None
    lab = frame.labels
    keep = (lab != SemanticClass.NONE) & (lab != SemanticClass.TERRAIN)
    depth = disparity_to_depth(sharp_disparity, info["scale"], info["shift"], max_depth=30.0)
    pts, _ = backproject(
        np.where(keep, depth, np.inf), frame.intrinsics, frame.sensor_pose.matrix(), max_depth=30.0
    )
    return cKDTree(pts if len(pts) else np.zeros((1, 3)) + 1e9)


def _phantoms(points: np.ndarray, world, tree: cKDTree) -> tuple[int, int]:
    """(phantom points, obstacle points) of a cloud: elevated points >= FREE_SPACE from / within it of a
    visible obstacle surface."""
    if len(points) == 0:
        return 0, 0
    h = points[:, 2] - world.ground_height(points[:, 0], points[:, 1])
    el = points[h > ELEVATED]
    if len(el) == 0:
        return 0, 0
    dist, _ = tree.query(el, distance_upper_bound=FREE_SPACE)
    far = ~np.isfinite(dist)
    return int(far.sum()), int((~far).sum())


def evaluate_world(world_name: str, segments: int, frames: int, seed: int) -> dict:
    """Per-frame metrics of the stand-in and of the masked / unmasked pipelines on one world's drives."""
    world, drives, skipped = render_drives(world_name, segments, frames, seed)
    model = SimulatedDepthModel()
    # same seed and random stream, no border blur: the reference for blur-attributable phantoms
    sharp = SimulatedDepthModel(SimulatedDepthConfig(edge_blur_px=0.0, grass_blur_px=0.0))
    fixed_m, fixed_u = _Fixed(), _Fixed()
    masked = MonoPerception(MonoPerceptionConfig(edge_mask=True), fixed_m)
    unmasked = MonoPerception(MonoPerceptionConfig(edge_mask=False), fixed_u)
    rows, post_ms, last_seg = [], [], None
    for seg, f in drives:
        if seg != last_seg:  # a new drive: the fit history starts again
            masked.reset()
            unmasked.reset()
            last_seg = seg
        disp = model.predict_frame(f)
        disp_sharp = sharp.predict_frame(f)
        fixed_m.disparity = fixed_u.disparity = disp
        o_abs, o_d1 = oracle_metrics(disp, f.depth)
        sparse = stcd_points(f)
        T = f.sensor_pose.matrix()
        t0 = time.perf_counter()
        cm = masked.process(f, sparse, T)
        post_ms.append((time.perf_counter() - t0) * 1000.0)
        cu = unmasked.process(f, sparse, T)
        tree = _surfaces(f)
        ph_m, ob_m = _phantoms(cm.points, world, tree)
        ph_u, ob_u = _phantoms(cu.points, world, tree)
        tm, tu = _sharp_surfaces(f, disp_sharp, cm.info), _sharp_surfaces(f, disp_sharp, cu.info)
        bph_m, bob_m = _phantoms(cm.points, world, tm) if tm else (0, 0)
        bph_u, bob_u = _phantoms(cu.points, world, tu) if tu else (0, 0)
        a_m, n_m, n_gt = _depth_absrel(masked.last_depth, f.depth, 20.0)
        a_u, n_u, _ = _depth_absrel(unmasked.last_depth, f.depth, 20.0)
        rows.append(
            dict(
                oracle_absrel=o_abs, oracle_delta1=o_d1, absrel=a_m, absrel_unmasked=a_u,
                coverage=n_m / max(n_gt, 1), coverage_unmasked=n_u / max(n_gt, 1),
                phantom_masked=ph_m, phantom_unmasked=ph_u, obstacle_masked=ob_m, obstacle_unmasked=ob_u,
                blur_phantom_masked=bph_m, blur_phantom_unmasked=bph_u,
                blur_obstacle_masked=bob_m, blur_obstacle_unmasked=bob_u,
                n_sparse=cm.info.get("n_points", 0), kept_previous=bool(cm.info.get("fit_kept_previous")),
            )
        )  # fmt: skip
    return {"rows": rows, "skipped": skipped, "post_ms": post_ms, "model": model.name}


def _depth_absrel(depth: np.ndarray | None, gt: np.ndarray, max_depth: float) -> tuple[float, int, int]:
    """AbsRel of a metric depth image over pixels with ground truth <= max_depth and a prediction;
    returns (AbsRel, predicted pixels, ground-truth pixels)."""
    has_gt = np.isfinite(gt) & (gt > 0) & (gt <= max_depth)
    if depth is None:
        return float("nan"), 0, int(has_gt.sum())
    ok = has_gt & np.isfinite(depth)
    if not ok.any():
        return float("nan"), 0, int(has_gt.sum())
    return float(np.mean(np.abs(depth[ok] - gt[ok]) / gt[ok])), int(ok.sum()), int(has_gt.sum())


def post_network_timing(frame: CameraFrame, disparity: np.ndarray, repeats: int) -> list[float]:
    """ms of MonoPerception.process given the disparity (rescaling + edge mask + back-projection), 640x360."""
    fixed = _Fixed()
    fixed.disparity = disparity
    pipe = MonoPerception(MonoPerceptionConfig(), fixed)
    sparse = stcd_points(frame)
    T = frame.sensor_pose.matrix()
    return time_ms(lambda: pipe.process(frame, sparse, T), repeats=repeats, warmup=2)


def network_timing(repeats: int) -> tuple[dict, dict]:
    """CPU ms of the ViT-S Depth Anything V2 network (random weights) per backend and input size."""
    import torch
    from transformers import DepthAnythingForDepthEstimation

    from stack.perception.mono import (
        DepthAnythingOnnx,
        DepthAnythingV2,
        export_onnx,
        network_input_size,
        vits_config,
    )

    torch.manual_seed(0)
    net = DepthAnythingForDepthEstimation(vits_config()).eval()
    rgb = np.random.default_rng(0).integers(0, 255, (360, 640, 3), dtype=np.uint8)
    sizes = {"518": 518, "644x364": (644, 364)}
    out: dict = {"torch": {}, "onnxruntime": {}}
    shapes: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        for key, size in sizes.items():
            w, h = network_input_size(640, 360, size)
            shapes[key] = f"{w}x{h}"
            model = DepthAnythingV2(network=net, input_size=size, device="cpu")
            out["torch"][key] = median(time_ms(lambda m=model: m.predict(rgb), repeats=repeats, warmup=1))
            path = export_onnx(net, Path(tmp) / f"da_{key}.onnx", width=w, height=h)
            onnx_model = DepthAnythingOnnx(path)
            out["onnxruntime"][key] = median(
                time_ms(lambda m=onnx_model: m.predict(rgb), repeats=repeats, warmup=1)
            )
    return out, shapes


def run(args: argparse.Namespace) -> dict:
    segments = 2 if args.quick else args.segments
    frames = 3 if args.quick else args.frames
    per_world, rows, post = {}, [], []
    for i, name in enumerate(args.worlds):
        res = evaluate_world(name, segments, frames, args.seed + 100 * i)
        r = res["rows"]
        rows += r
        post += res["post_ms"]
        per_world[name] = _summary(r) | {"frames": len(r), "skipped_frames": res["skipped"]}
    summary = _summary(rows)
    first = None
    if rows:
        from stack.sim import Simulator
        from stack.worlds import load_world

        sim = Simulator(load_world(args.worlds[0]), seed=args.seed)
        first = sim.camera_frame()
        disp = SimulatedDepthModel().predict_frame(first)
        post = post_network_timing(first, disp, repeats=10 if args.quick else 30)
    result = {
        "depth_model": "standin",
        "standin_oracle_absrel": summary["standin_oracle_absrel"],
        "standin_oracle_delta1": summary["standin_oracle_delta1"],
        "absrel": summary["absrel"],
        "absrel_unmasked": summary["absrel_unmasked"],
        "coverage": summary["coverage"],
        "phantom_removed_frac": summary["phantom_removed_frac"],
        "obstacle_kept_frac": summary["obstacle_kept_frac"],
        "blur_phantom_removed_frac": summary["blur_phantom_removed_frac"],
        "blur_obstacle_kept_frac": summary["blur_obstacle_kept_frac"],
        "fit_kept_previous_frames": summary["fit_kept_previous_frames"],
        "phantom_points": {"unmasked": summary["phantom_unmasked"], "masked": summary["phantom_masked"]},
        "obstacle_points": {"unmasked": summary["obstacle_unmasked"], "masked": summary["obstacle_masked"]},
        "post_network_ms": median(post),
        "frames": len(rows),
        "per_world": per_world,
        "targets": {
            "standin_oracle_absrel": "0.08 +- 0.01",
            "standin_oracle_delta1": "0.93 +- 0.02",
            "absrel": "<= 0.12",
            "phantom_removed_frac": ">= 0.80",
            "obstacle_kept_frac": ">= 0.90",
            "post_network_ms": "<= 15",
        },
    }
    if not args.no_network:
        net_ms, shapes = network_timing(repeats=1 if args.quick else 3)
        result["network_ms"] = net_ms
        result["network_input"] = shapes
        result["onnx_speedup"] = {k: net_ms["torch"][k] / net_ms["onnxruntime"][k] for k in net_ms["torch"]}
    return result


def _frac_removed(after: int, before: int) -> float:
    return 1.0 - after / before if before else float("nan")


def _ratio(a: int, b: int) -> float:
    return a / b if b else float("nan")


def _summary(rows: list[dict]) -> dict:
    def mean(key: str) -> float:
        vals = [r[key] for r in rows if np.isfinite(r[key])]
        return float(np.mean(vals)) if vals else float("nan")

    def total(key: str) -> int:
        return int(sum(r[key] for r in rows))

    ph_u, ph_m = total("phantom_unmasked"), total("phantom_masked")
    ob_u, ob_m = total("obstacle_unmasked"), total("obstacle_masked")
    return {
        "standin_oracle_absrel": mean("oracle_absrel"),
        "standin_oracle_delta1": mean("oracle_delta1"),
        "absrel": mean("absrel"),
        "absrel_unmasked": mean("absrel_unmasked"),
        "coverage": mean("coverage"),
        "phantom_unmasked": ph_u,
        "phantom_masked": ph_m,
        "obstacle_unmasked": ob_u,
        "obstacle_masked": ob_m,
        "phantom_removed_frac": 1.0 - ph_m / ph_u if ph_u else float("nan"),
        "obstacle_kept_frac": ob_m / ob_u if ob_u else float("nan"),
        "blur_phantom_unmasked": total("blur_phantom_unmasked"),
        "blur_phantom_masked": total("blur_phantom_masked"),
        "blur_phantom_removed_frac": _frac_removed(
            total("blur_phantom_masked"), total("blur_phantom_unmasked")
        ),
        "blur_obstacle_kept_frac": _ratio(total("blur_obstacle_masked"), total("blur_obstacle_unmasked")),
        "fit_kept_previous_frames": int(sum(r["kept_previous"] for r in rows)),
    }


def format_text(result: dict) -> str:
    lines = [f"perception benchmark ({result['frames']} frames, depth model: {result['depth_model']})"]
    tg = result["targets"]
    for key in (
        "standin_oracle_absrel",
        "standin_oracle_delta1",
        "absrel",
        "phantom_removed_frac",
        "obstacle_kept_frac",
        "post_network_ms",
    ):
        lines.append(f"  {key:24s} {result[key]:8.3f}   target {tg[key]}")
    lines.append(
        f"  absrel without edge mask  {result['absrel_unmasked']:.3f}; coverage {result['coverage']:.2f}"
    )
    lines.append(
        f"  blur-attributable phantoms (vs the blur-free stand-in surfaces): removed "
        f"{result['blur_phantom_removed_frac']:.3f}, "
        f"obstacle points kept {result['blur_obstacle_kept_frac']:.3f}"
    )
    lines.append(f"  phantom points {result['phantom_points']}, obstacle points {result['obstacle_points']}")
    for name, w in result["per_world"].items():
        lines.append(
            f"  {name}: frames {w['frames']} (skipped {w['skipped_frames']}), oracle AbsRel "
            f"{w['standin_oracle_absrel']:.3f} delta1 {w['standin_oracle_delta1']:.3f}, "
            f"AbsRel {w['absrel']:.3f}, phantoms removed {w['phantom_removed_frac']:.2f}, "
            f"obstacles kept {w['obstacle_kept_frac']:.2f}, blur phantoms removed "
            f"{w['blur_phantom_removed_frac']:.2f}, kept {w['blur_obstacle_kept_frac']:.2f}"
        )
    if "network_ms" in result:
        lines.append("  ViT-S network on CPU (random weights), median ms:")
        for key, shape in result["network_input"].items():
            t = result["network_ms"]["torch"][key]
            o = result["network_ms"]["onnxruntime"][key]
            lines.append(f"    {key:8s} ({shape}): torch {t:8.1f}  onnxruntime {o:8.1f}  (x{t / o:.2f})")
    return "\n".join(lines)
