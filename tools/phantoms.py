"""``python -m tools.phantoms``: the phantom attribution of the monocular cloud (``tools.attribution``) over
the frames of ``offroad-nav perf perception``, with the Sobel mask at extra dilation radii (``--dilations``)
to see how far a mask must reach.

Prints a text report, or the JSON result with ``--json``; ``--out FILE`` also writes the JSON.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from app.perf import perception
from stack.perception import MonoPerceptionConfig
from tools.attribution import CAUSES, DISCONTINUITY_RATIO, EDGE_BANDS, SURFACES, PhantomAttribution

log = logging.getLogger(__name__)


def _radii(value: str) -> tuple[int, ...]:
    radii = tuple(int(x) for x in value.split(",") if x)
    if any(not 0 <= r <= 30 for r in radii):
        raise argparse.ArgumentTypeError(f"dilation radii must lie in 0..30 px, got {value!r}")
    return radii


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m tools.phantoms", description=__doc__.split("\n\n")[0])
    perception.add_arguments(parser)
    parser.add_argument(
        "--dilations",
        type=_radii,
        default=(),
        help="comma-separated extra Sobel dilation radii (px, up to 30) to report phantom removed / obstacle "
        "kept for, e.g. 6,10,16,24,30: how far a mask must reach",
    )
    parser.add_argument("--json", action="store_true", help="print the JSON result instead of the text")
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON result to this file")
    return parser


def pipelines(dilations: tuple[int, ...] = ()) -> dict[str, MonoPerceptionConfig]:
    """perf perception's pipelines plus a Sobel pipeline per extra dilation radius (``sobel_d{r}``)."""
    return perception.PIPELINES | {f"sobel_d{r}": MonoPerceptionConfig(edge_dilation_px=r) for r in dilations}


def pairs(dilations: tuple[int, ...] = ()) -> dict[str, tuple[str, str]]:
    """perf perception's pairs plus (``sobel_d{r}``, unmasked) per extra dilation radius."""
    return perception.PAIRS | {f"sobel_d{r}": (f"sobel_d{r}", "unmasked") for r in dilations}


def _split(rows: list[dict], group: str, keys, msk: str, unm: str) -> dict:
    """Phantoms of each ``{group}_{key}`` count: without / with the mask, share, removed."""
    ph_u = perception.row_total(rows, f"{unm}_phantom")
    out = {}
    for k in keys:
        u = perception.row_total(rows, f"{unm}_{group}_{k}")
        m = perception.row_total(rows, f"{msk}_{group}_{k}")
        out[k] = {
            "unmasked": u,
            "masked": m,
            "share": u / ph_u if ph_u else float("nan"),
            "removed_frac": perception.frac_removed(m, u),
        }
    return out


def attribute(rows: list[dict], pair_names: dict[str, tuple[str, str]]) -> dict:
    """Per pair: perf perception's figures plus phantoms by cause, by surface and by edge band."""
    total = perception.row_total
    detectors = perception.summarize(rows, pair_names)["detectors"]
    for name, (msk, unm) in pair_names.items():
        causes = {
            c: {
                "unmasked": total(rows, f"{unm}_{c}"),
                "masked": total(rows, f"{msk}_{c}"),
                "removed_frac": perception.frac_removed(total(rows, f"{msk}_{c}"), total(rows, f"{unm}_{c}")),
            }
            for c in CAUSES
        }
        blur_u = causes["border_blur"]["unmasked"] + causes["grass_blur"]["unmasked"]
        blur_m = causes["border_blur"]["masked"] + causes["grass_blur"]["masked"]
        bands = _split(rows, "band", EDGE_BANDS, msk, unm)
        for k, v in bands.items():
            v["points_removed_frac"] = perception.frac_removed(
                total(rows, f"{msk}_points_band_{k}"), total(rows, f"{unm}_points_band_{k}")
            )
        detectors[name] |= {
            # by cause (the blur-free twin), beside perf perception's geometric blur band
            "blur_caused_removed_frac": perception.frac_removed(blur_m, blur_u),
            "phantom_causes": causes,
            "phantom_surfaces": _split(rows, "surface", SURFACES, msk, unm),
            "phantom_edge_bands": bands,
            # a mask that removed every phantom within 12 px of a true discontinuity and nothing beyond
            "phantom_removed_bound_12px": 1.0 - bands[">12px"]["share"],
        }
    return detectors


def run(args: argparse.Namespace) -> dict:
    """The attribution over every world of ``args.worlds``: all frames together and per world."""
    dilations = tuple(args.dilations)
    rows, per_world_summary, _post, _widths = perception.evaluate_worlds(
        args, pipelines=pipelines(dilations), pairs=pairs(dilations), analysis=PhantomAttribution
    )
    per_world = {}
    for name in args.worlds:
        world_rows = [r for r in rows if r["world"] == name]
        per_world[name] = {"frames": per_world_summary[name]["frames"]} | {
            "detectors": attribute(world_rows, pairs(dilations))
        }
    return {"frames": len(rows), "detectors": attribute(rows, pairs(dilations)), "per_world": per_world}


def _cause_line(name: str, d: dict) -> str:
    c = d["phantom_causes"]
    parts = ", ".join(f"{k} {v['unmasked']} -> removed {v['removed_frac']:.2f}" for k, v in c.items())
    return (
        f"    {name:6s}: all removed {d['phantom_removed_frac']:.3f}, blur-only removed "
        f"{d['blur_caused_removed_frac']:.3f}, within {perception.BLUR_BAND_PX} px "
        f"{d['blur_phantom_removed_frac']:.3f}, obstacle kept {d['obstacle_kept_frac']:.3f}; {parts}"
    )


def _where_lines(d: dict) -> list[str]:
    surf = ", ".join(
        f"{k} {v['share']:.2f} (removed {v['removed_frac']:.2f})" for k, v in d["phantom_surfaces"].items()
    )
    bands = ", ".join(
        f"{k} {v['share']:.2f} (removed {v['removed_frac']:.2f}; "
        f"of all points there {v['points_removed_frac']:.2f})"
        for k, v in d["phantom_edge_bands"].items()
    )
    return [
        f"  where the sobel pair's phantoms lie (share of the unmasked ones, removed by the mask); true "
        f"depth discontinuities: neighbour depths differ > {DISCONTINUITY_RATIO:g}x:",
        f"    surface shown: {surf}",
        f"    distance from a discontinuity: {bands}",
        f"    a mask that removed every phantom within 12 px and none beyond would remove "
        f"{d['phantom_removed_bound_12px']:.2f}",
    ]


def format_text(result: dict) -> str:
    """The report: causes per pair, where the Sobel pair's phantoms lie, extra dilation radii, per world."""
    lines = [f"phantom attribution ({result['frames']} frames); by cause (blur-free twin of each pixel):"]
    dets = result["detectors"]
    lines += [_cause_line(name, d) for name, d in dets.items() if name in perception.PAIRS]
    lines += _where_lines(dets["sobel"])
    extra = {k: d for k, d in dets.items() if k.startswith("sobel_d")}
    if extra:
        lines.append("  Sobel mask at other dilation radii (+ the default 4 px on the far side):")
        lines += [
            f"    {k[len('sobel_d') :]:>3s} px: phantoms removed {d['phantom_removed_frac']:.3f}, "
            f"obstacle points kept {d['obstacle_kept_frac']:.3f}"
            for k, d in extra.items()
        ]
    for name, w in result["per_world"].items():
        lines.append(f"  {name}: frames {w['frames']}")
        lines += [_cause_line(det, d) for det, d in w["detectors"].items() if det in perception.PAIRS]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    result = run(args)
    text = json.dumps(result, indent=2, default=float)
    if args.out is not None:
        args.out.write_text(text + "\n")
        log.info("wrote %s", args.out)
    sys.stdout.write((text if args.json else format_text(result)) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
