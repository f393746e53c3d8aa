"""Perception: stand-in calibration, rescaled-depth AbsRel, phantom points with/without edge masking, timings.

Frames are rendered in the medium and hard worlds by the built-in simulator: short drives (frames every
0.5 s at 1 m/s) from random collision-free start poses. Frames whose camera looks into a wall of grass or an
obstacle (median depth < 1.5 m) are skipped and counted; the calibration of the stand-in is measured on the
rest (the sim's grass gives every pixel an independent random depth inside the volume, which no smooth
predictor can match; the figures without grass pixels are reported too).

Phantom points (the issue's definition): cloud points more than 0.3 m above the true terrain
(``World.ground_height`` at their x, y) that lie in free space, at least 0.5 m from every obstacle of the
world geometry (boxes, trunks, crowns, rocks, grass volumes; ``ObstacleGeometry``); elevated points within
0.5 m of an obstacle are the true obstacle points. Each phantom is attributed to a cause by its pixel's
twin in the blur-free stand-in (same random stream, same scale and shift): a twin that is no phantom means
the blur made it (``grass_blur`` inside the grass-blur zone, else ``border_blur``), otherwise ``depth_error``
(the low-frequency error, the noise and their effect on the fit). "blur-only" fractions count the first two.
Where the phantoms lie is reported too: the true surface their pixel shows (terrain, grass, crown, the world's
boundary walls, other solids) and the pixel's distance from the nearest true depth discontinuity (0-4, 4-12,
beyond 12 px), with the share of all points the mask removes in each band; a phantom beyond 12 px shows the
interior of a surface, out of any edge mask's reach.
Every frame goes through three pipelines on the same disparity: unmasked, the Sobel mask (default), Canny.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from app.perf._timing import median, time_ms
from stack.core import CameraFrame, Pose2D, SemanticClass
from stack.perception import (
    MonoPerception,
    MonoPerceptionConfig,
    SimulatedDepthConfig,
    SimulatedDepthModel,
    stcd_points,
)
from stack.perception.mono import (
    ObstacleGeometry,
    backproject,
    border_width_px,
    discontinuity_distance_px,
    disparity_to_depth,
    oracle_metrics,
)

#: Points higher than this above the terrain are "elevated" (the costmap's obstacle threshold) (m).
ELEVATED = 0.3
#: An elevated point farther than this from every obstacle of the world lies in free space (m).
FREE_SPACE = 0.5
#: Max depth of the cloud and of the rescaled-depth AbsRel (m).
MAX_DEPTH = 20.0
#: Why a phantom exists: the border blur, the grass blur, or plain depth error (low-frequency + noise + fit).
CAUSES = ("border_blur", "grass_blur", "depth_error")
#: Where a phantom's pixel lies: the true surface it shows (the world's boundary walls apart from the other
#: solids, as they fill many frames) ...
SURFACES = {
    "terrain": (SemanticClass.NONE, SemanticClass.TERRAIN),
    "grass": (SemanticClass.GRASS,),
    "crown": (SemanticClass.CROWN,),
    "wall": (SemanticClass.WALL,),
    "solid": (SemanticClass.CUBE, SemanticClass.TRUNK, SemanticClass.ROCK),
}
#: ... and its distance from the nearest true depth discontinuity (px, 640 x 360): the border blur reaches
#: about 7 px (3 sigma of the 6 px 10-90 % rise), the default Sobel mask about 10 (perf perception's
#: ``points removed`` per band); beyond 12 px no edge mask can reach a point.
EDGE_BANDS = {"0-4px": (0.0, 4.0), "4-12px": (4.0, 12.0), ">12px": (12.0, np.inf)}
#: A true depth discontinuity: neighbouring pixels whose depths differ by more than this ratio.
DISCONTINUITY_RATIO = 1.1
#: The pipelines every frame goes through (same disparity): no mask, the default Sobel mask, Canny.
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
    parser.add_argument(
        "--dilations",
        type=lambda v: tuple(int(x) for x in v.split(",") if x),
        default=(),
        help="comma-separated extra Sobel dilation radii (px, up to 30) to report phantom removed / obstacle "
        "kept for, e.g. 6,10,16,24,30: how far a mask must reach",
    )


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


class _Counterfactual:
    """The pipeline's cloud classified per pixel, against the same pixels of the blur-free stand-in
    disparity rescaled with the same (scale, shift): a phantom whose blur-free twin is not a phantom is
    due to the blur (on grass when the pixel lies in the grass-blur zone), otherwise to depth error (the
    low-frequency error, the noise and their effect on the fit)."""

    def __init__(self, geo: ObstacleGeometry) -> None:
        self.geo = geo

    def _status(self, depth: np.ndarray, frame: CameraFrame) -> np.ndarray:
        """Flat (H*W) int8: 0 no point, 1 phantom, 2 obstacle point, 3 other point."""
        st = np.zeros(depth.size, np.int8)
        pts, idx = backproject(depth, frame.intrinsics, frame.sensor_pose.matrix(), max_depth=MAX_DEPTH)
        ph, ob = self.geo.classify(pts, elevated=ELEVATED, free_space=FREE_SPACE)
        st[idx] = 3
        st[idx[ob]] = 2
        st[idx[ph]] = 1
        return st

    def counts(
        self,
        depth: np.ndarray | None,
        info: dict,
        sharp: np.ndarray,
        grass_zone: np.ndarray,
        frame: CameraFrame,
        *,
        gain: np.ndarray | None = None,
        surface: np.ndarray | None = None,
        band: np.ndarray | None = None,
    ) -> dict:
        """Phantom / obstacle point counts of one cloud, phantoms split by cause (``gain``: the pipeline's
        local gain field, applied to the twin too), and, given the flat per-pixel indices ``surface`` (into
        SURFACES) and ``band`` (into EDGE_BANDS), phantoms by surface and phantoms and points by band."""
        keys = ("phantom", "obstacle", *CAUSES)
        keys += tuple(f"surface_{k}" for k in SURFACES) if surface is not None else ()
        keys += (
            tuple(f"{w}_{k}" for w in ("band", "points_band") for k in EDGE_BANDS) if band is not None else ()
        )
        if depth is None:
            return dict.fromkeys(keys, 0)
        st = self._status(depth, frame)
        twin = disparity_to_depth(sharp, info["scale"], info["shift"], max_depth=MAX_DEPTH, gain=gain)
        st_sharp = self._status(np.where(np.isfinite(depth), twin, np.inf), frame)
        ph = st == 1
        blur = ph & (st_sharp != 1)
        out = {
            "phantom": int(ph.sum()),
            "obstacle": int((st == 2).sum()),
            "border_blur": int((blur & ~grass_zone).sum()),
            "grass_blur": int((blur & grass_zone).sum()),
            "depth_error": int((ph & (st_sharp == 1)).sum()),
        }
        if surface is not None:
            n = np.bincount(surface[ph], minlength=len(SURFACES))
            out |= {f"surface_{k}": int(n[i]) for i, k in enumerate(SURFACES)}
        if band is not None:
            n = np.bincount(band[ph], minlength=len(EDGE_BANDS))
            pts = np.bincount(band[st != 0], minlength=len(EDGE_BANDS))
            out |= {f"band_{k}": int(n[i]) for i, k in enumerate(EDGE_BANDS)}
            out |= {f"points_band_{k}": int(pts[i]) for i, k in enumerate(EDGE_BANDS)}
        return out


def _where(frame: CameraFrame) -> tuple[np.ndarray, np.ndarray]:
    """Flat per-pixel indices into SURFACES (the true surface) and EDGE_BANDS (distance from the nearest
    true depth discontinuity)."""
    lut = np.zeros(max(SemanticClass) + 1, np.int64)
    for i, classes in enumerate(SURFACES.values()):
        lut[list(classes)] = i
    surface = lut[np.asarray(frame.labels).ravel()]
    dist = discontinuity_distance_px(frame.depth, min_ratio=DISCONTINUITY_RATIO).ravel()
    edges = [lo for lo, _ in list(EDGE_BANDS.values())[1:]]
    return surface, np.digitize(dist, edges)


def _grass_zone(frame: CameraFrame, cfg: SimulatedDepthConfig) -> np.ndarray:
    """Flat bool (H*W): pixels the stand-in's grass blur reaches (its blend weight > 1 %)."""
    grass = (frame.labels == SemanticClass.GRASS).astype(np.float32)
    if not grass.any() or cfg.grass_blur_px <= 0:
        return np.zeros(grass.size, bool)
    sigma = cfg.grass_blur_px * frame.rgb.shape[1] / cfg.reference_width / 2.563
    return (cv2.GaussianBlur(grass, (0, 0), sigma, sigma) * 2.0 > 0.01).ravel()


def _pipelines(dilations: tuple[int, ...] = ()) -> dict[str, MonoPerceptionConfig]:
    """PIPELINES plus a Sobel pipeline per extra dilation radius (``sobel_d{r}``)."""
    return PIPELINES | {f"sobel_d{r}": MonoPerceptionConfig(edge_dilation_px=r) for r in dilations}


def _pairs(dilations: tuple[int, ...] = ()) -> dict[str, tuple[str, str]]:
    """PAIRS plus (``sobel_d{r}``, unmasked) per extra dilation radius."""
    return PAIRS | {f"sobel_d{r}": (f"sobel_d{r}", "unmasked") for r in dilations}


def evaluate_world(
    world_name: str,
    segments: int,
    frames: int,
    seed: int,
    calib_seeds: int = 4,
    *,
    dilations: tuple[int, ...] = (),
) -> dict:
    """Per-frame metrics of the stand-in and of the unmasked / Sobel-masked / Canny-masked pipelines (and of
    the Sobel mask at each extra dilation radius in ``dilations``)."""
    world, drives, skipped = render_drives(world_name, segments, frames, seed)
    cfg = SimulatedDepthConfig(seed=seed)
    model = SimulatedDepthModel(cfg)
    # same seed and random stream, no blur: the per-pixel twin that attributes phantoms to the blur
    sharp = SimulatedDepthModel(cfg.model_copy(update={"edge_blur_px": 0.0, "grass_blur_px": 0.0}))
    # border width: the blur alone (no drift, low-frequency error or noise)
    blur_only = SimulatedDepthModel(
        cfg.model_copy(
            update={
                "lowfreq_rel_scale": 0.0,
                "noise_rel_std": 0.0,
                "scale_drift_std": 0.0,
                "shift_drift_std": 0.0,
            }
        )
    )
    cf = _Counterfactual(ObstacleGeometry(world))
    pipes = {}
    for name, mcfg in _pipelines(dilations).items():
        fixed = _Fixed()
        pipes[name] = (fixed, MonoPerception(mcfg, fixed))
    rows, post_ms, widths, last_seg = [], [], [], None
    calib = [
        SimulatedDepthModel(cfg.model_copy(update={"seed": seed + 1000 * k})) for k in range(calib_seeds)
    ]
    for seg, f in drives:
        if seg != last_seg:  # a new drive: the fit history starts again
            for _, pipe in pipes.values():
                pipe.reset()
            for k, c in enumerate(calib):
                c.reset(seed=seed + 1000 * k + seg)
            last_seg = seg
        disp = model.predict_frame(f)
        disp_sharp = sharp.predict_frame(f)
        no_grass = np.where(f.labels == SemanticClass.GRASS, np.inf, f.depth)
        # calibration: the mean over independent stand-in streams (one field realisation per drive and seed
        # is a noisy sample of a heavy-tailed, slowly varying error: one stream gives +-0.01 on AbsRel)
        o_abs, o_d1, g_abs, g_d1 = np.mean(
            [
                (*oracle_metrics(d, f.depth), *oracle_metrics(d, no_grass))
                for d in (c.predict_frame(f) for c in calib)
            ],
            axis=0,
        )
        width, n_steps = border_width_px(
            blur_only.predict_frame(f), np.where(np.isinf(no_grass), np.nan, f.depth)
        )
        if n_steps:
            widths.append(width)
        sparse = stcd_points(f)
        zone = _grass_zone(f, cfg)
        surface, band = _where(f)
        row = dict(
            oracle_absrel=o_abs, oracle_delta1=o_d1, oracle_absrel_no_grass=g_abs, oracle_delta1_no_grass=g_d1
        )
        for name, (fixed, pipe) in pipes.items():
            fixed.disparity = disp
            t0 = time.perf_counter()
            depth, info = pipe.depth(f, sparse)
            if name == "sobel":
                post_ms.append((time.perf_counter() - t0) * 1000.0)
                row["n_sparse"] = info.get("n_points", 0)
                row["kept_previous"] = bool(info.get("fit_kept_previous"))
            a, n, n_gt = _depth_absrel(depth, f.depth, MAX_DEPTH)
            row[f"{name}_absrel"] = a
            row[f"{name}_coverage"] = n / max(n_gt, 1)
            gain = None if pipe.last_gain is None else pipe.last_gain.full()
            counts = cf.counts(depth, info, disp_sharp, zone, f, gain=gain, surface=surface, band=band)
            for k, v in counts.items():
                row[f"{name}_{k}"] = v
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


def run(args: argparse.Namespace) -> dict:
    segments = 2 if args.quick else args.segments
    frames = 3 if args.quick else args.frames
    dilations = tuple(args.dilations)
    per_world, rows, post, widths, all_widths = {}, [], [], {}, []
    for i, name in enumerate(args.worlds):
        res = evaluate_world(
            name, segments, frames, args.seed + 100 * i, args.calib_seeds, dilations=dilations
        )
        r = res["rows"]
        rows += r
        post += res["post_ms"]
        widths[name] = float(np.median(res["border_widths"])) if res["border_widths"] else float("nan")
        all_widths += res["border_widths"]
        per_world[name] = _summary(r, dilations) | {
            "frames": len(r),
            "skipped_frames": res["skipped"],
            "border_width_px": widths[name],
        }
    summary = _summary(rows, dilations)
    summary["border_width_px"] = float(np.median(all_widths)) if all_widths else float("nan")
    if rows:
        from stack.sim import Simulator
        from stack.worlds import load_world

        sim = Simulator(load_world(args.worlds[0]), seed=args.seed)
        first = sim.camera_frame()
        disp = SimulatedDepthModel().predict_frame(first)
        post = post_network_timing(first, disp, repeats=10 if args.quick else 30)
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
        "post_network_ms": median(post),
        "frames": len(rows),
        "detectors": summary["detectors"],
        "per_world": per_world,
        "targets": {
            "standin_oracle_absrel": "0.08 +- 0.01",
            "standin_oracle_delta1": "0.93 +- 0.02",
            "absrel": "<= 0.12",
            "phantom_removed_frac": ">= 0.80",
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


#: Top-level numbers (the issue's JSON keys first); the phantom figures are the default (Sobel) mask's.
_HEADLINE = (
    "standin_oracle_absrel",
    "standin_oracle_delta1",
    "absrel",
    "phantom_removed_frac",
    "obstacle_kept_frac",
    "post_network_ms",
    "standin_oracle_absrel_no_grass",
    "standin_oracle_delta1_no_grass",
    "absrel_unmasked",
    "coverage",
    "blur_phantom_removed_frac",
    "border_width_px",
    "phantom_causes",
    "phantom_surfaces",
    "phantom_edge_bands",
    "phantom_removed_bound_12px",
    "fit_kept_previous_frames",
)


def _frac_removed(after: int, before: int) -> float:
    return 1.0 - after / before if before else float("nan")


def _summary(rows: list[dict], dilations: tuple[int, ...] = ()) -> dict:
    def mean(key: str) -> float:
        vals = [r[key] for r in rows if np.isfinite(r[key])]
        return float(np.mean(vals)) if vals else float("nan")

    def total(key: str) -> int:
        return int(sum(r[key] for r in rows))

    detectors = {}
    for name, (msk, unm) in _pairs(dilations).items():
        causes = {
            c: {
                "unmasked": total(f"{unm}_{c}"),
                "masked": total(f"{msk}_{c}"),
                "removed_frac": _frac_removed(total(f"{msk}_{c}"), total(f"{unm}_{c}")),
            }
            for c in CAUSES
        }
        blur_u = causes["border_blur"]["unmasked"] + causes["grass_blur"]["unmasked"]
        blur_m = causes["border_blur"]["masked"] + causes["grass_blur"]["masked"]
        ph_u = total(f"{unm}_phantom")

        def split(group: str, keys, msk=msk, unm=unm, ph_u=ph_u) -> dict:
            """Phantoms of each ``{group}_{key}`` count: without / with the mask, share, removed."""
            out = {}
            for k in keys:
                u, m = total(f"{unm}_{group}_{k}"), total(f"{msk}_{group}_{k}")
                out[k] = {
                    "unmasked": u,
                    "masked": m,
                    "share": u / ph_u if ph_u else float("nan"),
                    "removed_frac": _frac_removed(m, u),
                }
            return out

        surfaces = split("surface", SURFACES)
        bands = split("band", EDGE_BANDS)
        for k, v in bands.items():
            v["points_removed_frac"] = _frac_removed(
                total(f"{msk}_points_band_{k}"), total(f"{unm}_points_band_{k}")
            )
        ob_u, ob_m = total(f"{unm}_obstacle"), total(f"{msk}_obstacle")
        detectors[name] = {
            "phantom_points": {"unmasked": total(f"{unm}_phantom"), "masked": total(f"{msk}_phantom")},
            "obstacle_points": {"unmasked": ob_u, "masked": ob_m},
            "phantom_removed_frac": _frac_removed(total(f"{msk}_phantom"), total(f"{unm}_phantom")),
            "obstacle_kept_frac": ob_m / ob_u if ob_u else float("nan"),
            "blur_phantom_removed_frac": _frac_removed(blur_m, blur_u),
            "phantom_causes": causes,
            "phantom_surfaces": surfaces,
            "phantom_edge_bands": bands,
            # a mask that removed every phantom within 12 px of a true discontinuity and nothing beyond
            "phantom_removed_bound_12px": 1.0 - bands[">12px"]["share"],
            "absrel": mean(f"{msk}_absrel"),
            "coverage": mean(f"{msk}_coverage"),
        }
    sob = detectors["sobel"]
    return {
        "standin_oracle_absrel": mean("oracle_absrel"),
        "standin_oracle_delta1": mean("oracle_delta1"),
        "standin_oracle_absrel_no_grass": mean("oracle_absrel_no_grass"),
        "standin_oracle_delta1_no_grass": mean("oracle_delta1_no_grass"),
        "absrel": sob["absrel"],
        "absrel_unmasked": mean("unmasked_absrel"),
        "coverage": sob["coverage"],
        "phantom_removed_frac": sob["phantom_removed_frac"],
        "obstacle_kept_frac": sob["obstacle_kept_frac"],
        "blur_phantom_removed_frac": sob["blur_phantom_removed_frac"],
        "phantom_causes": sob["phantom_causes"],
        "phantom_surfaces": sob["phantom_surfaces"],
        "phantom_edge_bands": sob["phantom_edge_bands"],
        "phantom_removed_bound_12px": sob["phantom_removed_bound_12px"],
        "border_width_px": float("nan"),
        "fit_kept_previous_frames": int(sum(r["kept_previous"] for r in rows)),
        "detectors": detectors,
    }


def format_text(result: dict) -> str:
    lines = [
        f"perception benchmark ({result['frames']} frames, depth model: {result['depth_model']}; "
        f"stand-in {result['standin']})"
    ]
    tg = result["targets"]
    what = {
        "standin_oracle_absrel": "stand-in vs truth after oracle affine fit, all valid px, mean of seeds",
        "standin_oracle_delta1": "same, fraction within 25 %",
        "absrel": "rescaled metric depth (STCD RANSAC + EMA, Sobel mask), px <= 20 m",
        "phantom_removed_frac": "Sobel mask: share of all phantoms removed",
        "obstacle_kept_frac": "Sobel mask: share of true obstacle points kept",
        "post_network_ms": "rescale + mask + back-projection, 640x360, median",
    }
    for key, text in what.items():
        lines.append(f"  {key:24s} {result[key]:8.3f}   target {tg[key]:14s} {text}")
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
    lines.append(
        "  phantoms = points > 0.3 m above the true terrain and >= 0.5 m from every obstacle of the world "
        "(solids, crowns, grass); by cause (blur-free twin of each pixel):"
    )
    for name, d in result["detectors"].items():
        if name not in PAIRS:
            continue
        c = d["phantom_causes"]
        parts = ", ".join(f"{k} {v['unmasked']} -> removed {v['removed_frac']:.2f}" for k, v in c.items())
        lines.append(
            f"    {name:5s}: all removed {d['phantom_removed_frac']:.3f}, blur-only removed "
            f"{d['blur_phantom_removed_frac']:.3f}, obstacle kept {d['obstacle_kept_frac']:.3f}; {parts}"
        )
    lines.append(
        f"  where the sobel pair's phantoms lie (share of the unmasked ones, removed by the mask); true "
        f"depth discontinuities: neighbour depths differ > {DISCONTINUITY_RATIO:g}x:"
    )
    surf = ", ".join(
        f"{k} {v['share']:.2f} (removed {v['removed_frac']:.2f})"
        for k, v in result["phantom_surfaces"].items()
    )
    lines.append(f"    surface shown: {surf}")
    bands = ", ".join(
        f"{k} {v['share']:.2f} (removed {v['removed_frac']:.2f}; "
        f"of all points there {v['points_removed_frac']:.2f})"
        for k, v in result["phantom_edge_bands"].items()
    )
    lines.append(f"    distance from a discontinuity: {bands}")
    lines.append(
        f"    a mask that removed every phantom within 12 px and none beyond would remove "
        f"{result['phantom_removed_bound_12px']:.2f}"
    )
    extra = {k: d for k, d in result["detectors"].items() if k.startswith("sobel_d")}
    if extra:
        lines.append("  Sobel mask at other dilation radii (+ the default 4 px on the far side):")
        for k, d in extra.items():
            lines.append(
                f"    {k[len('sobel_d') :]:>3s} px: phantoms removed {d['phantom_removed_frac']:.3f}, "
                f"obstacle points kept {d['obstacle_kept_frac']:.3f}"
            )
    for name, w in result["per_world"].items():
        lines.append(
            f"  {name}: frames {w['frames']} (skipped {w['skipped_frames']}), oracle AbsRel "
            f"{w['standin_oracle_absrel']:.3f} delta1 {w['standin_oracle_delta1']:.3f}, "
            f"AbsRel {w['absrel']:.3f}, border width {w['border_width_px']:.1f} px"
        )
        for det, d in w["detectors"].items():
            if det not in PAIRS:
                continue
            c = d["phantom_causes"]
            lines.append(
                f"    {det:5s}: all removed {d['phantom_removed_frac']:.2f}, blur-only "
                f"{d['blur_phantom_removed_frac']:.2f} (border {c['border_blur']['removed_frac']:.2f}, grass "
                f"{c['grass_blur']['removed_frac']:.2f}), "
                f"depth error {c['depth_error']['removed_frac']:.2f}; "
                f"obstacle kept {d['obstacle_kept_frac']:.2f}; phantoms {d['phantom_points']['unmasked']} "
                f"(blur {c['border_blur']['unmasked'] + c['grass_blur']['unmasked']})"
            )
    if "network_ms" in result:
        lines.append("  ViT-S network on CPU (random weights), median ms:")
        for key, shape in result["network_input"].items():
            t = result["network_ms"]["torch"][key]
            o = result["network_ms"]["onnxruntime"][key]
            lines.append(f"    {key:8s} ({shape}): torch {t:8.1f}  onnxruntime {o:8.1f}  (x{t / o:.2f})")
    return "\n".join(lines)
