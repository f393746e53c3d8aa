"""``python -m tools.mask_sweep``: the edge mask's parameters against ``offroad-nav perf perception``'s
phantom figures, over the same frames: for each (Sobel threshold scale, dilation, far-side dilation) the
share of all phantoms removed, of the phantoms within the blur band removed, and of the obstacle points
kept.

The grid is ``--thresholds`` x ``--dilations`` at ``--far-sides``; every variant runs beside the unmasked
pipeline on the same disparity. Prints a table, or the JSON result with ``--json``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import logging
import sys

from app.perf import perception
from stack.perception import MonoPerceptionConfig

log = logging.getLogger(__name__)


def _floats(value: str) -> tuple[float, ...]:
    out = tuple(float(x) for x in value.split(",") if x)
    if not out or any(not 0.0 < v <= 4.0 for v in out):
        raise argparse.ArgumentTypeError(f"threshold scales must lie in (0, 4], got {value!r}")
    return out


def _ints(value: str) -> tuple[int, ...]:
    out = tuple(int(x) for x in value.split(",") if x)
    if not out or any(not 0 <= v <= 30 for v in out):
        raise argparse.ArgumentTypeError(f"radii must lie in 0..30 px, got {value!r}")
    return out


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m tools.mask_sweep", description=__doc__.split("\n\n")[0])
    perception.add_arguments(parser)
    parser.add_argument("--thresholds", type=_floats, default=(0.5, 0.75, 1.0, 1.5), help="Sobel scales")
    parser.add_argument("--dilations", type=_ints, default=(3, 5, 7), help="dilation radii (px)")
    parser.add_argument("--far-sides", type=_ints, default=(4,), help="far-side extra dilations (px)")
    parser.add_argument("--json", action="store_true", help="print the JSON result instead of the table")
    return parser


def variants(args: argparse.Namespace) -> dict[str, MonoPerceptionConfig]:
    """One Sobel pipeline per grid point, named ``t{scale}_d{dilation}_f{far side}``, and perf perception's
    default mask as ``sobel`` (its headline pipeline), whether or not the grid holds it."""
    out = {"sobel": perception.PIPELINES["sobel"]}
    for t, d, f in itertools.product(args.thresholds, args.dilations, args.far_sides):
        cfg = MonoPerceptionConfig(edge_threshold_scale=t, edge_dilation_px=d, edge_far_side_px=f)
        if cfg != out["sobel"]:
            out[f"t{t:g}_d{d}_f{f}"] = cfg
    return out


def run(args: argparse.Namespace) -> dict:
    """The figures of every variant (against the unmasked pipeline), all worlds together."""
    grid = variants(args)
    pipes = {"unmasked": perception.PIPELINES["unmasked"], **grid}
    pairs = {name: (name, "unmasked") for name in grid}
    rows, _per_world, _post, _widths = perception.evaluate_worlds(args, pipelines=pipes, pairs=pairs)
    dets = perception.summarize(rows, pairs)["detectors"]
    keys = ("phantom_removed_frac", "blur_phantom_removed_frac", "obstacle_kept_frac", "coverage")
    return {
        "frames": len(rows),
        "blur_band_px": perception.BLUR_BAND_PX,
        "variants": {name: {k: dets[name][k] for k in keys} for name in grid},
    }


def format_text(result: dict) -> str:
    lines = [
        f"edge mask sweep ({result['frames']} frames; blur band {result['blur_band_px']} px)",
        "  variant            all removed  blur-band removed  obstacle kept  coverage",
    ]
    for name, v in result["variants"].items():
        lines.append(
            f"  {name:18s} {v['phantom_removed_frac']:11.3f} {v['blur_phantom_removed_frac']:18.3f} "
            f"{v['obstacle_kept_frac']:14.3f} {v['coverage']:9.3f}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    result = run(args)
    sys.stdout.write(
        (json.dumps(result, indent=2, default=float) if args.json else format_text(result)) + "\n"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
