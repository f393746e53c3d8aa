"""Perception: stand-in calibration, rescaled-depth AbsRel, phantom points with/without edge masking, timings.

Frames are rendered in the medium and hard worlds by the built-in simulator: short drives (frames every
0.5 s at 1 m/s) from random collision-free start poses. Frames whose camera looks into a wall of grass or an
obstacle (median depth < 1.5 m) are skipped and counted; the calibration of the stand-in is measured on the
rest (the sim's grass gives every pixel an independent random depth inside the volume, which no smooth
predictor can match; the figures without grass pixels are reported too).

Phantom points: cloud points more than 0.3 m above the true terrain (``World.ground_height`` at their x, y)
that lie in free space, at least 0.5 m from every obstacle of the world geometry (boxes, trunks, crowns,
rocks, grass volumes; ``ObstacleGeometry``); elevated points within 0.5 m of an obstacle are the true
obstacle points. Every frame goes through the same disparity unmasked, with the Sobel mask (default), with
Canny, and without the local gain field; the report compares each mask with its unmasked twin.
The edge mask's claim is about the blur: ``blur_phantom_removed_frac`` is the share removed of the phantoms
whose pixel lies within the blur band of a true depth discontinuity (``BLUR_BAND_PX``: 3 sigma of the
stand-in's border blur; the distance from the nearest pixel pair whose true depths differ by more than
10 %), beside ``phantom_removed_frac`` over all phantoms (most of which are depth error far from any
discontinuity, out of any edge mask's reach). Each pipeline's phantoms are counted per pixel distance
(``phantom_edge_px``, 1 px bins), so the report also gives the removed share for other band widths.
``evaluate_world`` takes a per-frame analysis (``FrameAnalysis``) so that research tools can attribute the
phantoms further without repeating the frame loop.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Protocol

import numpy as np

from app.perf._depth_metrics import (
    DISCONTINUITY_RATIO,
    border_width_px,
    discontinuity_distance_px,
    oracle_metrics,
)
from app.perf._phantom_geometry import ObstacleGeometry
from app.perf._timing import median, time_ms
from stack.core import CameraFrame, Pose2D, SemanticClass
from stack.perception import (
    MonoPerception,
    MonoPerceptionConfig,
    SimulatedDepthConfig,
    SimulatedDepthModel,
    stcd_points,
)
from stack.perception.mono import backproject
from stack.worlds import World

#: Points higher than this above the terrain are "elevated" (the costmap's obstacle threshold) (m).
ELEVATED = 0.3
#: An elevated point farther than this from every obstacle of the world lies in free space (m).
FREE_SPACE = 0.5
#: Max depth of the cloud and of the rescaled-depth AbsRel (m).
MAX_DEPTH = 20.0
#: The pipelines every frame goes through (same disparity): no mask, the default Sobel mask, Canny, and the
#: first two without the local gain field.
PIPELINES = {
    "unmasked": MonoPerceptionConfig(edge_mask=False),
    "sobel": MonoPerceptionConfig(),
    "canny": MonoPerceptionConfig(edge_detector="canny"),
    "unmasked_affine": MonoPerceptionConfig(edge_mask=False, local_gain=False),
    "sobel_affine": MonoPerceptionConfig(local_gain=False),
}
#: (masked, unmasked) pipeline pairs compared in the report: the two detectors, and the Sobel mask without
#: the local gain field (one affine fit per frame, the paper's rescaling).
PAIRS = {
    "sobel": ("sobel", "unmasked"),
    "canny": ("canny", "unmasked"),
    "affine": ("sobel_affine", "unmasked_affine"),
}
#: 10-90 % rise of a Gaussian-blurred step, in sigmas (2 x 1.2816).
_RISE_PER_SIGMA = 2.563
#: The blur band (px, 640 x 360): 3 sigma of the stand-in's 6 px border blur, where its blur still moves a
#: pixel's depth; a phantom farther from every true discontinuity is depth error, not blur.
BLUR_BAND_PX = round(3.0 * SimulatedDepthConfig().edge_blur_px / _RISE_PER_SIGMA)
#: Phantoms are counted per pixel distance from the nearest true discontinuity, ceil(distance) in
#: 0..EDGE_BINS, and one last bin for farther (or no discontinuity in the frame).
EDGE_BINS = 30
#: The band widths (px) the report gives the removed share for.
BAND_TABLE = (2, 3, 4, 5, BLUR_BAND_PX, 10, 14, 20)
#: Pixel status codes of ``pixel_status``.
NO_POINT, PHANTOM, OBSTACLE, OTHER = 0, 1, 2, 3


class FrameAnalysis(Protocol):
    """Extra per-frame figures of ``evaluate_world``: ``start_frame`` once per frame (after the stand-in's
    prediction), ``counts`` once per pipeline; its keys land in the row as ``{pipeline}_{key}``."""

    def start_frame(self, frame: CameraFrame) -> None: ...

    def counts(
        self,
        status: np.ndarray,
        depth: np.ndarray | None,
        info: dict,
        pipe: MonoPerception,
        frame: CameraFrame,
    ) -> dict[str, int]: ...


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quick", action="store_true", help="fewer frames and network repeats")
    parser.add_argument("--worlds", nargs="+", default=["medium", "hard"], help="worlds to render")
    parser.add_argument("--segments", type=int, default=6, help="drives per world")
    parser.add_argument("--frames", type=int, default=4, help="frames per drive")
    parser.add_argument("--no-network", action="store_true", help="skip the ViT-S CPU timings")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--calib-seeds",
        type=int,
        default=4,
        help="stand-in random streams averaged for its oracle AbsRel/delta1",
    )


class _Fixed:
    """A depth model that returns a precomputed disparity (both pipelines see the same prediction)."""

    name = "standin"

    def __init__(self) -> None:
        self.disparity: np.ndarray | None = None

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        return self.disparity


def render_drives(world_name: str, segments: int, frames: int, seed: int) -> tuple[World, list, int]:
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


def pixel_status(geo: ObstacleGeometry, depth: np.ndarray, frame: CameraFrame) -> np.ndarray:
    """Flat (H*W) int8 status of each pixel's back-projected point: NO_POINT, PHANTOM, OBSTACLE or OTHER."""
    st = np.zeros(depth.size, np.int8)
    pts, idx = backproject(depth, frame.intrinsics, frame.sensor_pose.matrix(), max_depth=MAX_DEPTH)
    ph, ob = geo.classify(pts, elevated=ELEVATED, free_space=FREE_SPACE)
    st[idx] = OTHER
    st[idx[ob]] = OBSTACLE
    st[idx[ph]] = PHANTOM
    return st


class _Calibration:
    """The stand-in's calibration figures per frame: oracle AbsRel / delta1 (mean over ``seeds``
    independent random streams, with and without grass pixels) and the border width of the blur alone."""

    def __init__(self, cfg: SimulatedDepthConfig, seeds: int) -> None:
        self.seed = cfg.seed
        self.models = [
            SimulatedDepthModel(cfg.model_copy(update={"seed": cfg.seed + 1000 * k})) for k in range(seeds)
        ]
        # border width: the blur alone (no drift, low-frequency error or noise)
        self.blur_only = SimulatedDepthModel(
            cfg.model_copy(
                update={
                    "lowfreq_rel_scale": 0.0,
                    "noise_rel_std": 0.0,
                    "scale_drift_std": 0.0,
                    "shift_drift_std": 0.0,
                }
            )
        )

    def reset(self, segment: int) -> None:
        for k, c in enumerate(self.models):
            c.reset(seed=self.seed + 1000 * k + segment)

    def frame(self, f: CameraFrame) -> tuple[dict, float | None]:
        """(calibration row entries, border width or None without a depth step) of one frame."""
        no_grass = np.where(f.labels == SemanticClass.GRASS, np.inf, f.depth)
        # the mean over independent stand-in streams (one field realisation per drive and seed is a noisy
        # sample of a heavy-tailed, slowly varying error: one stream gives +-0.01 on AbsRel)
        o_abs, o_d1, g_abs, g_d1 = np.mean(
            [
                (*oracle_metrics(d, f.depth), *oracle_metrics(d, no_grass))
                for d in (c.predict_frame(f) for c in self.models)
            ],
            axis=0,
        )
        width, n_steps = border_width_px(
            self.blur_only.predict_frame(f), np.where(np.isinf(no_grass), np.nan, f.depth)
        )
        row = dict(
            oracle_absrel=o_abs, oracle_delta1=o_d1, oracle_absrel_no_grass=g_abs, oracle_delta1_no_grass=g_d1
        )
        return row, (width if n_steps else None)


def edge_bins(frame: CameraFrame) -> np.ndarray:
    """Flat (H*W) int: each pixel's ceil(distance) in px from the nearest true depth discontinuity, capped
    at EDGE_BINS + 1 (farther, or none in the frame)."""
    d = discontinuity_distance_px(frame.depth, min_ratio=DISCONTINUITY_RATIO).ravel()
    return np.minimum(np.ceil(np.minimum(d, EDGE_BINS + 1)), EDGE_BINS + 1).astype(np.intp)


def _pipeline_row(
    name: str, depth: np.ndarray | None, f: CameraFrame, geo: ObstacleGeometry, bins: np.ndarray
) -> tuple[dict, np.ndarray]:
    """AbsRel, coverage, phantom / obstacle point counts and the phantoms per edge distance (``bins``, from
    :func:`edge_bins`) of one pipeline's depth (and the pixel status)."""
    a, n, n_gt = _depth_absrel(depth, f.depth, MAX_DEPTH)
    st = pixel_status(geo, depth, f) if depth is not None else np.zeros(f.depth.size, np.int8)
    return {
        f"{name}_absrel": a,
        f"{name}_coverage": n / max(n_gt, 1),
        f"{name}_phantom": int((st == PHANTOM).sum()),
        f"{name}_obstacle": int((st == OBSTACLE).sum()),
        f"{name}_phantom_edge_px": np.bincount(bins[st == PHANTOM], minlength=EDGE_BINS + 2).tolist(),
    }, st


def evaluate_world(
    world_name: str,
    segments: int,
    frames: int,
    seed: int,
    calib_seeds: int = 4,
    *,
    pipelines: dict[str, MonoPerceptionConfig] | None = None,
    analysis: Callable[[World, SimulatedDepthConfig], FrameAnalysis] | None = None,
) -> dict:
    """Per-frame metrics of the stand-in and of each pipeline (default PIPELINES); ``analysis``, built from
    the world and the stand-in's configuration, adds its own per-pipeline counts to each row."""
    world, drives, skipped = render_drives(world_name, segments, frames, seed)
    cfg = SimulatedDepthConfig(seed=seed)
    model = SimulatedDepthModel(cfg)
    extra = analysis(world, cfg) if analysis is not None else None
    geo = ObstacleGeometry(world)
    pipes = {}
    for name, mcfg in (pipelines if pipelines is not None else PIPELINES).items():
        fixed = _Fixed()
        pipes[name] = (fixed, MonoPerception(mcfg, fixed))
    calib = _Calibration(cfg, calib_seeds)
    rows, post_ms, widths, last_seg = [], [], [], None
    for seg, f in drives:
        if seg != last_seg:  # a new drive: the fit history starts again
            for _, pipe in pipes.values():
                pipe.reset()
            calib.reset(seg)
            last_seg = seg
        disp = model.predict_frame(f)
        if extra is not None:
            extra.start_frame(f)
        row, width = calib.frame(f)
        if width is not None:
            widths.append(width)
        sparse = stcd_points(f)
        bins = edge_bins(f)
        for name, (fixed, pipe) in pipes.items():
            fixed.disparity = disp
            t0 = time.perf_counter()
            depth, info = pipe.depth(f, sparse)
            if name == "sobel":
                post_ms.append((time.perf_counter() - t0) * 1000.0)
                row["n_sparse"] = info.get("n_points", 0)
                row["kept_previous"] = bool(info.get("fit_kept_previous"))
            counts, st = _pipeline_row(name, depth, f, geo, bins)
            row |= counts
            if extra is not None:
                row |= {f"{name}_{k}": v for k, v in extra.counts(st, depth, info, pipe, f).items()}
        rows.append(row)
    return {
        "rows": rows,
        "skipped": skipped,
        "post_ms": post_ms,
        "model": model.name,
        "border_widths": widths,
    }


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


def _quick(args: argparse.Namespace) -> tuple[int, int]:
    """(drives per world, frames per drive) of this run."""
    return (2, 3) if args.quick else (args.segments, args.frames)


def _median_or_nan(values: list[float]) -> float:
    return float(np.median(values)) if values else float("nan")


def evaluate_worlds(
    args: argparse.Namespace,
    *,
    pipelines: dict[str, MonoPerceptionConfig] | None = None,
    pairs: dict[str, tuple[str, str]] | None = None,
    analysis: Callable[[World, SimulatedDepthConfig], FrameAnalysis] | None = None,
) -> tuple[list[dict], dict, list[float], list[float]]:
    """Every world of ``args.worlds``: (all rows, each with its ``world``; per-world summaries; post-network
    ms; border widths)."""
    segments, frames = _quick(args)
    per_world, rows, post, all_widths = {}, [], [], []
    for i, name in enumerate(args.worlds):
        res = evaluate_world(
            name,
            segments,
            frames,
            args.seed + 100 * i,
            args.calib_seeds,
            pipelines=pipelines,
            analysis=analysis,
        )
        rows += [r | {"world": name} for r in res["rows"]]
        post += res["post_ms"]
        all_widths += res["border_widths"]
        per_world[name] = summarize(res["rows"], pairs) | {
            "frames": len(res["rows"]),
            "skipped_frames": res["skipped"],
            "border_width_px": _median_or_nan(res["border_widths"]),
        }
    return rows, per_world, post, all_widths


def _post_network_ms(args: argparse.Namespace) -> float:
    """Median ms of the post-network steps on the first world's start frame."""
    from stack.sim import Simulator
    from stack.worlds import load_world

    sim = Simulator(load_world(args.worlds[0]), seed=args.seed)
    first = sim.camera_frame()
    disp = SimulatedDepthModel().predict_frame(first)
    return median(post_network_timing(first, disp, repeats=10 if args.quick else 30))


def run(args: argparse.Namespace) -> dict:
    rows, per_world, post, all_widths = evaluate_worlds(args)
    summary = summarize(rows)
    summary["border_width_px"] = _median_or_nan(all_widths)
    cfg = SimulatedDepthConfig()
    result = {
        "depth_model": "standin",
        "calib_seeds": args.calib_seeds,
        "standin": {
            "lowfreq_rel_scale": cfg.lowfreq_rel_scale,
            "lowfreq_tail": cfg.lowfreq_tail,
            "edge_blur_px": cfg.edge_blur_px,
            "grass_blur_px": cfg.grass_blur_px,
            "noise_rel_std": cfg.noise_rel_std,
        },
        **{k: summary[k] for k in _HEADLINE if k != "post_network_ms"},
        "post_network_ms": _post_network_ms(args) if rows else median(post),
        "blur_band_px": BLUR_BAND_PX,
        "blur_target_met": bool(
            summary["blur_phantom_removed_frac"] >= 0.80 and summary["obstacle_kept_frac"] >= 0.90
        ),
        "frames": len(rows),
        "detectors": summary["detectors"],
        "per_world": per_world,
        "targets": {
            "standin_oracle_absrel": "0.08 +- 0.01",
            "standin_oracle_delta1": "0.93 +- 0.02",
            "absrel": "<= 0.12",
            "phantom_removed_frac": "(all phantoms)",
            "blur_phantom_removed_frac": ">= 0.80",
            "obstacle_kept_frac": ">= 0.90",
            "post_network_ms": "<= 15",
            "border_width_px": "~6 at 640 x 360",
        },
    }
    if not args.no_network:
        net_ms, shapes = network_timing(repeats=1 if args.quick else 3)
        result["network_ms"] = net_ms
        result["network_input"] = shapes
        result["onnx_speedup"] = {k: net_ms["torch"][k] / net_ms["onnxruntime"][k] for k in net_ms["torch"]}
    return result


#: Top-level numbers (the JSON keys of the targets first); the phantom figures are the default (Sobel) mask's.
_HEADLINE = (
    "standin_oracle_absrel",
    "standin_oracle_delta1",
    "absrel",
    "phantom_removed_frac",
    "blur_phantom_removed_frac",
    "obstacle_kept_frac",
    "post_network_ms",
    "standin_oracle_absrel_no_grass",
    "standin_oracle_delta1_no_grass",
    "absrel_unmasked",
    "coverage",
    "border_width_px",
    "fit_kept_previous_frames",
)


def frac_removed(after: int, before: int) -> float:
    """Share of ``before`` that a mask removed, leaving ``after`` (NaN when there was nothing)."""
    return 1.0 - after / before if before else float("nan")


def row_mean(rows: list[dict], key: str) -> float:
    """Mean of the finite values of ``key`` over ``rows`` (NaN when none)."""
    vals = [r[key] for r in rows if np.isfinite(r[key])]
    return float(np.mean(vals)) if vals else float("nan")


def row_total(rows: list[dict], key: str) -> int:
    """Sum of ``key`` over ``rows``."""
    return int(sum(r[key] for r in rows))


def row_hist(rows: list[dict], key: str) -> np.ndarray:
    """Element-wise sum of the histogram lists ``key`` over ``rows``."""
    return np.sum([r[key] for r in rows], axis=0, dtype=np.int64) if rows else np.zeros(EDGE_BINS + 2, int)


def band_figures(masked: np.ndarray, unmasked: np.ndarray, band_px: int) -> tuple[float, float]:
    """(share removed, share of all unmasked phantoms) of the phantoms within ``band_px`` of a true
    discontinuity, from the per-distance histograms of ``edge_bins``."""
    m, u = int(masked[: band_px + 1].sum()), int(unmasked[: band_px + 1].sum())
    total = int(unmasked.sum())
    return frac_removed(m, u), (u / total if total else float("nan"))


def summarize(rows: list[dict], pairs: dict[str, tuple[str, str]] | None = None) -> dict:
    """Headline figures and, per (masked, unmasked) pair (default PAIRS), the phantom / obstacle points with
    and without the mask, the shares removed / kept, AbsRel and coverage."""
    detectors = {}
    for name, (msk, unm) in (pairs if pairs is not None else PAIRS).items():
        ob_u, ob_m = row_total(rows, f"{unm}_obstacle"), row_total(rows, f"{msk}_obstacle")
        ph_u, ph_m = row_total(rows, f"{unm}_phantom"), row_total(rows, f"{msk}_phantom")
        hist_u, hist_m = row_hist(rows, f"{unm}_phantom_edge_px"), row_hist(rows, f"{msk}_phantom_edge_px")
        bands = {b: band_figures(hist_m, hist_u, b) for b in BAND_TABLE}
        detectors[name] = {
            "phantom_points": {"unmasked": ph_u, "masked": ph_m},
            "obstacle_points": {"unmasked": ob_u, "masked": ob_m},
            "phantom_removed_frac": frac_removed(ph_m, ph_u),
            "blur_phantom_removed_frac": bands[BLUR_BAND_PX][0],
            "blur_phantom_share": bands[BLUR_BAND_PX][1],
            "band_removed_frac": {str(b): v[0] for b, v in bands.items()},
            "band_share": {str(b): v[1] for b, v in bands.items()},
            "phantom_edge_px": {"unmasked": hist_u.tolist(), "masked": hist_m.tolist()},
            "obstacle_kept_frac": ob_m / ob_u if ob_u else float("nan"),
            "absrel": row_mean(rows, f"{msk}_absrel"),
            "coverage": row_mean(rows, f"{msk}_coverage"),
        }
    sob = detectors["sobel"]
    return {
        "standin_oracle_absrel": row_mean(rows, "oracle_absrel"),
        "standin_oracle_delta1": row_mean(rows, "oracle_delta1"),
        "standin_oracle_absrel_no_grass": row_mean(rows, "oracle_absrel_no_grass"),
        "standin_oracle_delta1_no_grass": row_mean(rows, "oracle_delta1_no_grass"),
        "absrel": sob["absrel"],
        "absrel_unmasked": row_mean(rows, "unmasked_absrel"),
        "coverage": sob["coverage"],
        "phantom_removed_frac": sob["phantom_removed_frac"],
        "blur_phantom_removed_frac": sob["blur_phantom_removed_frac"],
        "obstacle_kept_frac": sob["obstacle_kept_frac"],
        "border_width_px": float("nan"),
        "fit_kept_previous_frames": int(sum(r["kept_previous"] for r in rows)),
        "detectors": detectors,
    }


def _headline_lines(result: dict) -> list[str]:
    tg = result["targets"]
    what = {
        "standin_oracle_absrel": "stand-in vs truth after oracle affine fit, all valid px, mean of seeds",
        "standin_oracle_delta1": "same, fraction within 25 %",
        "absrel": "rescaled metric depth (STCD RANSAC + EMA, Sobel mask), px <= 20 m",
        "phantom_removed_frac": "Sobel mask: share of all phantoms removed",
        "blur_phantom_removed_frac": f"same, of the phantoms within {BLUR_BAND_PX} px of a discontinuity",
        "obstacle_kept_frac": "Sobel mask: share of true obstacle points kept",
        "post_network_ms": "rescale + mask + back-projection, 640x360, median",
    }
    lines = [f"  {key:24s} {result[key]:8.3f}   target {tg[key]:14s} {text}" for key, text in what.items()]
    widths = ", ".join(f"{n} {w['border_width_px']:.1f}" for n, w in result["per_world"].items())
    lines.append(
        f"  stand-in without grass pixels: AbsRel {result['standin_oracle_absrel_no_grass']:.3f} "
        f"delta1 {result['standin_oracle_delta1_no_grass']:.3f}; border 10-90 % width (px, median over "
        f"vertical depth steps): {widths}"
    )
    lines.append(
        f"  absrel without edge mask {result['absrel_unmasked']:.3f}; "
        f"masked coverage {result['coverage']:.2f}"
    )
    return lines


def detector_lines(detectors: dict, indent: str = "    ") -> list[str]:
    """One line per pair of PAIRS: phantoms removed, obstacle points kept, phantom count."""
    return [
        f"{indent}{name:6s}: phantoms removed {d['phantom_removed_frac']:.3f} (within {BLUR_BAND_PX} px of a "
        f"discontinuity {d['blur_phantom_removed_frac']:.3f}, {d['blur_phantom_share']:.2f} of them), "
        f"obstacle points kept {d['obstacle_kept_frac']:.3f}; phantoms {d['phantom_points']['unmasked']} -> "
        f"{d['phantom_points']['masked']}"
        for name, d in detectors.items()
        if name in PAIRS
    ]


def band_lines(detectors: dict, indent: str = "    ") -> list[str]:
    """Per pair: the share removed (and the share of all phantoms) within each band width of BAND_TABLE."""
    lines = [f"{indent}removed within B px of a true discontinuity (share of all phantoms there):"]
    for name, d in detectors.items():
        if name in PAIRS:
            removed, share = d["band_removed_frac"], d["band_share"]
            parts = ", ".join(f"{b} {removed[b]:.2f} ({share[b]:.2f})" for b in removed)
            lines.append(f"{indent}  {name:6s}: {parts}")
    return lines


def format_text(result: dict) -> str:
    lines = [
        f"perception benchmark ({result['frames']} frames, depth model: {result['depth_model']}; "
        f"stand-in {result['standin']})"
    ]
    lines += _headline_lines(result)
    lines.append(
        "  phantoms = points > 0.3 m above the true terrain and >= 0.5 m from every obstacle of the world "
        "(solids, crowns, grass):"
    )
    lines += detector_lines(result["detectors"])
    lines += band_lines(result["detectors"])
    verdict = "met" if result["blur_target_met"] else "NOT met"
    lines.append(
        f"  blur-band target (blur_phantom_removed_frac >= 0.80 at obstacle_kept_frac >= 0.90): {verdict}"
    )
    for name, w in result["per_world"].items():
        lines.append(
            f"  {name}: frames {w['frames']} (skipped {w['skipped_frames']}), oracle AbsRel "
            f"{w['standin_oracle_absrel']:.3f} delta1 {w['standin_oracle_delta1']:.3f}, "
            f"AbsRel {w['absrel']:.3f}, border width {w['border_width_px']:.1f} px"
        )
        lines += detector_lines(w["detectors"], indent="      ")
    if "network_ms" in result:
        lines.append("  ViT-S network on CPU (random weights), median ms:")
        for key, shape in result["network_input"].items():
            t = result["network_ms"]["torch"][key]
            o = result["network_ms"]["onnxruntime"][key]
            lines.append(f"    {key:8s} ({shape}): torch {t:8.1f}  onnxruntime {o:8.1f}  (x{t / o:.2f})")
    return "\n".join(lines)
