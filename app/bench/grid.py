"""A sweep's search space: ``--param KEY=V1,V2,...`` parsed and checked against the tunables, and its
points (the full grid, or a seeded random sample of it).

Values are YAML scalars or flow lists (``2``, ``0.5``, ``true``, ``teb``, ``[0.25, 0.4]``); commas inside
brackets belong to the value. With ``--random``, ``LO..HI`` draws uniformly from that range (whole numbers
for an integer parameter). A key that is unknown or not tunable, or a value its model refuses, is an error
naming the key, before anything runs.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from stack.config import ParamError, StackConfig, apply_params, tunables

Point = dict[str, Any]


class SweepError(ValueError):
    """A bad ``--param`` (or search option): the message names the key."""


@dataclass(frozen=True)
class Range:
    """``LO..HI`` of a random search."""

    lo: float
    hi: float


@dataclass(frozen=True)
class SweepParam:
    """One swept key: its listed values, or a range (random search only)."""

    key: str
    values: tuple[Any, ...] = ()
    span: Range | None = None


def _split_top(text: str) -> list[str]:
    """Split on the commas outside brackets."""
    parts, depth, cur = [], 0, ""
    for ch in text:
        if ch in "[{(":
            depth += 1
        elif ch in "]})":
            depth -= 1
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    return [p.strip() for p in parts]


def _value(key: str, text: str) -> Any:
    if not text:
        raise SweepError(f"--param {key}: an empty value")
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        value = None
    if isinstance(value, dict) or value is None:
        raise SweepError(f"--param {key}: {text!r} is not a value (a number, true/false, a name, [a, b])")
    return value


def parse_param(text: str) -> SweepParam:
    """``KEY=V1,V2,...`` or ``KEY=LO..HI``; ``SweepError`` naming the key for a malformed one."""
    key, sep, rest = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise SweepError(f"--param {text!r}: expected KEY=V1,V2,... (e.g. ground.csf.rigidness=1,2,3)")
    if ".." in rest and not rest.lstrip().startswith("["):
        lo, _, hi = rest.partition("..")
        try:
            span = Range(float(lo), float(hi))
        except ValueError:
            raise SweepError(f"--param {key}: {rest!r} is not a range LO..HI") from None
        if not (math.isfinite(span.lo) and math.isfinite(span.hi) and span.lo < span.hi):
            raise SweepError(f"--param {key}: the range {rest!r} needs finite LO < HI")
        return SweepParam(key, span=span)
    values = tuple(_value(key, v) for v in _split_top(rest))
    if len({json.dumps(v) for v in values}) != len(values):
        raise SweepError(f"--param {key}: a value is listed twice")
    return SweepParam(key, values=values)


def check_params(params: Sequence[SweepParam], bases: Sequence[StackConfig]) -> None:
    """``SweepError`` naming the key when a key is unknown, not tunable or given twice, or a listed value
    (or a range's ends) is refused on top of any of ``bases`` (the configurations the sweep runs)."""
    known = {t.key: t for t in tunables(bases[0])}
    seen: set[str] = set()
    for p in params:
        if p.key in seen:
            raise SweepError(f"--param {p.key} is given twice")
        seen.add(p.key)
        if p.key not in known:
            raise SweepError(f"--param {p.key}: not a tunable parameter (see GET /params/schema)")
        kind = known[p.key].type
        if p.span is not None and kind not in ("float", "int"):
            raise SweepError(f"--param {p.key}: a range needs a number parameter, this one is {kind}")
        candidates = p.values if p.span is None else (_cast(kind, p.span.lo), _cast(kind, p.span.hi))
        for base in bases:
            for v in candidates:
                try:
                    apply_params(base, {p.key: v})
                except ParamError as err:
                    msg = "; ".join(m for k, m in err.errors if k == p.key) or str(err)
                    raise SweepError(f"--param {p.key}={v}: {msg}") from None


def _cast(kind: str, v: float) -> float | int:
    return int(round(v)) if kind == "int" else float(v)


def grid_points(params: Sequence[SweepParam]) -> list[Point]:
    """Every combination of the listed values, the first key varying slowest."""
    spans = [p.key for p in params if p.span is not None]
    if spans:
        raise SweepError(f"--param {spans[0]}: a range LO..HI needs --random N (a grid needs values)")
    return [
        dict(zip([p.key for p in params], combo, strict=True))
        for combo in itertools.product(*[p.values for p in params])
    ]


def random_points(params: Sequence[SweepParam], n: int, seed: int, base: StackConfig) -> list[Point]:
    """``n`` distinct points drawn with ``seed``: a listed key takes one of its values, a range key a
    uniform value (whole for an integer parameter, else rounded to 4 decimals). A grid smaller than ``n``
    is returned whole."""
    if n < 1:
        raise SweepError(f"--random {n}: needs at least one point")
    kinds = {t.key: t.type for t in tunables(base)}
    if all(p.span is None for p in params):
        grid = grid_points(params)
        if len(grid) <= n:
            return grid
        rng = np.random.default_rng(seed)
        return [grid[int(k)] for k in sorted(rng.choice(len(grid), size=n, replace=False))]
    rng = np.random.default_rng(seed)
    out: list[Point] = []
    seen: set[str] = set()
    for _ in range(n * 50):
        point: Point = {}
        for p in params:
            if p.span is None:
                point[p.key] = p.values[int(rng.integers(len(p.values)))]
            elif kinds[p.key] == "int":
                point[p.key] = int(rng.integers(math.ceil(p.span.lo), math.floor(p.span.hi) + 1))
            else:
                point[p.key] = round(float(rng.uniform(p.span.lo, p.span.hi)), 4)
        if point_id(point) not in seen:
            seen.add(point_id(point))
            out.append(point)
        if len(out) == n:
            break
    return out


def point_id(point: Point) -> str:
    """A point's identity (canonical JSON): what makes two sweeps' points the same point."""
    return json.dumps(point, sort_keys=True, separators=(",", ":"))


def point_label(point: Point) -> str:
    """``rigidness=2, thresholds=[0.3]``: each key's last part with its value."""
    return ", ".join(f"{k.rsplit('.', 1)[-1]}={json.dumps(v)}" for k, v in point.items())
