"""The families of procedural worlds and the documented range of every parameter.

A parameter not given by the user is drawn uniformly from its family's range with the world's random
generator, so a seed fixes the whole world; a given one must lie in the range. Heights of crowns are above
the local ground; the robot's body is 1.2 m tall, so a lowest branch below that blocks it and one above is
driven under. The simulator refuses poses steeper than 30 deg (``RobotModel.max_slope_deg``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

Family = Literal["forest", "gates", "rocks", "rolling", "slope", "grass", "mixed"]
FAMILIES: tuple[Family, ...] = get_args(Family)


@dataclass(frozen=True)
class ParamRange:
    """A parameter's closed range [``lo``, ``hi``], its unit and meaning."""

    lo: float
    hi: float
    unit: str
    description: str


def _r(lo: float, hi: float, unit: str, description: str) -> ParamRange:
    return ParamRange(lo, hi, unit, description)


_TREES = {
    "tree_density": _r(0.0, 1.5, "trees/100 m2", "scattered firs"),
    "low_crown_fraction": _r(0.2, 0.8, "", "share of firs whose lowest branch is below the body (0.2-0.9 m)"),
}

#: Per family: parameter name -> range. The README's table is this dictionary.
FAMILY_RANGES: dict[Family, dict[str, ParamRange]] = {
    "forest": {
        "tree_density": _r(1.0, 4.0, "trees/100 m2", "firs over the arena"),
        "crown_radius": _r(0.8, 2.0, "m", "mean crown radius at its base (each fir: 0.7-1.3 x)"),
        "low_crown_fraction": _r(0.2, 0.8, "", "share of firs with the lowest branch 0.2-0.9 m above ground "
                                 "(below the body); the others 1.6-3.0 m (above it)"),
        "rock_density": _r(0.0, 1.0, "rocks/100 m2", "scattered rocks"),
    },
    "gates": {
        "gap_width": _r(2.6, 3.8, "m", "opening between the crown edges of a gate"),
        "row_spacing": _r(4.5, 7.0, "m", "distance between successive rows of firs along x"),
        "gap_offset": _r(1.0, 3.0, "m", "lateral offset of the openings, alternating side row by row"),
        "crown_radius": _r(1.0, 1.8, "m", "crown radius of the row firs (lowest branch 0.2-0.9 m: below the "
                           "body)"),
    },
    "rocks": {
        "gap_width": _r(2.6, 3.8, "m", "opening in each rock barrier"),
        "row_spacing": _r(5.0, 8.0, "m", "distance between successive barriers along x"),
        "gap_offset": _r(1.0, 4.0, "m", "lateral offset of the openings, alternating side"),
        "rock_height": _r(0.5, 2.0, "m", "barrier rock height above ground"),
        "cube_density": _r(0.0, 2.0, "cubes/100 m2", "scattered one-metre cubes between the barriers"),
    },
    "rolling": {
        "amplitude": _r(0.3, 1.5, "m", "peak terrain height about its mean"),
        "wavelength": _r(8.0, 25.0, "m", "dominant wavelength of the hills"),
        **_TREES,
    },
    "slope": {
        "slope_deg": _r(8.0, 29.0, "deg", "ramp slope (the robot's limit is 30 deg)"),
        "ramp_height": _r(1.0, 3.0, "m", "height of the plateau the ramps lead to"),
        "ramp_heading_deg": _r(-45.0, 45.0, "deg", "direction of the ramps' fall line from +x"),
        "rock_density": _r(0.0, 0.5, "rocks/100 m2", "scattered rocks"),
    },
    "grass": {
        "patch_count": _r(2.0, 6.0, "", "high-grass patches across the start-goal lines (rounded)"),
        "grass_height": _r(0.5, 2.0, "m", "grass height above ground"),
        "patch_depth": _r(2.0, 6.0, "m", "patch size along the route"),
        "patch_width": _r(4.0, 12.0, "m", "patch size across the route"),
        **_TREES,
    },
    "mixed": {
        "amplitude": _r(0.2, 0.8, "m", "peak terrain height about its mean"),
        "wavelength": _r(10.0, 25.0, "m", "dominant wavelength of the hills"),
        "tree_density": _r(0.5, 2.0, "trees/100 m2", "scattered firs"),
        "low_crown_fraction": _TREES["low_crown_fraction"],
        "rock_density": _r(0.2, 0.8, "rocks/100 m2", "scattered rocks"),
        "patch_count": _r(1.0, 3.0, "", "high-grass patches across the start-goal lines (rounded)"),
        "grass_height": _r(0.5, 2.0, "m", "grass height above ground"),
    },
}  # fmt: skip


def draw_params(family: Family, rng: np.random.Generator, given: dict[str, float] | None = None) -> dict:
    """Every parameter of ``family``: ``given`` values (checked against the ranges) and the rest drawn
    uniformly. Raises ``ValueError`` naming an unknown family, an unknown parameter or a value out of
    range."""
    if family not in FAMILY_RANGES:
        raise ValueError(f"unknown family {family!r}; families: {', '.join(FAMILIES)}")
    ranges = FAMILY_RANGES[family]
    given = dict(given or {})
    unknown = sorted(set(given) - set(ranges))
    if unknown:
        raise ValueError(f"unknown parameter(s) {unknown} for family {family!r}; known: {sorted(ranges)}")
    out: dict[str, float] = {}
    for name, r in ranges.items():
        draw = float(rng.uniform(r.lo, r.hi))  # drawn even when given, so the other draws do not shift
        if name in given:
            v = float(given[name])
            if not (r.lo <= v <= r.hi):
                raise ValueError(f"parameter {name}={v:g} out of range [{r.lo:g}, {r.hi:g}] for {family!r}")
            draw = v
        out[name] = round(draw, 4)
    return out
