"""Reusing finished runs: resume an interrupted benchmark, or share runs between benchmarks.

A run is fully determined by the code, the protocol, its configuration (with the mono variant resolved to
the preset's values), world, goal and seed: the ablation's "edge mask on, smoothing on" variant is the full
benchmark's ``mono-stcd`` run by run. ``--reuse DIR`` takes such runs from ``DIR`` instead of driving them
again, but only when ``DIR``'s runs come from the same commit and the same protocol (``run_meta.json``,
written at the start of every benchmark); anything else is an error, never a silent mix.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from collections.abc import Sequence
from pathlib import Path

from stack.bench import EpisodeResult, EpisodeSpec, Protocol, read_jsonl, stack_config

log = logging.getLogger(__name__)

META_FILE = "run_meta.json"
#: result files of a benchmark folder that may hold finished runs, in order of preference
RESULT_FILES = ("runs.jsonl", "runs.partial.jsonl", "runs.reused.jsonl")

RunKey = tuple[str, str, str, int, bool | None, bool | None]


def write_meta(out: Path, *, commit: str, dirty: bool, protocol: Protocol) -> None:
    """Record what produced the runs of ``out`` (read back by :func:`load_reusable`)."""
    meta = {"commit": commit, "dirty": dirty, "protocol": dataclasses.asdict(protocol)}
    (out / META_FILE).write_text(json.dumps(meta, indent=1, sort_keys=True) + "\n")


def read_meta(out: Path) -> dict | None:
    """The record :func:`write_meta` left in ``out`` (None when there is none)."""
    path = Path(out) / META_FILE
    return json.loads(path.read_text()) if path.exists() else None


def _variant(config: str, world: str, edge_mask: bool | None, smoothing: bool | None) -> tuple:
    """(edge mask, smoothing) as the run used them: ``None`` resolved to the preset's value (mono only)."""
    if not config.startswith("mono"):
        return (None, None)
    if edge_mask is None or smoothing is None:
        mono = stack_config(config, world).perception.mono  # type: ignore[arg-type]
        edge_mask = mono.edge_mask if edge_mask is None else edge_mask
        smoothing = mono.smoothing if smoothing is None else smoothing
    return (bool(edge_mask), bool(smoothing))


def run_key(
    config: str, world: str, goal: str, seed: int, *, edge_mask: bool | None, smoothing: bool | None
) -> RunKey:
    """What makes two runs the same run."""
    return (config, world, goal, int(seed), *_variant(config, world, edge_mask, smoothing))


def check_meta(d: Path, *, commit: str, protocol: Protocol) -> None:
    """``ValueError`` unless the runs in folder ``d`` come from ``commit`` and ``protocol`` (its
    ``run_meta.json``)."""
    meta = read_meta(d)
    if meta is None:
        raise ValueError(f"--reuse {d}: no {META_FILE} there (not a benchmark folder, or an older one)")
    if meta.get("commit") != commit or commit == "unknown":
        raise ValueError(f"--reuse {d}: its runs come from commit {meta.get('commit')}, this is {commit}")
    want = dataclasses.asdict(protocol)
    if meta.get("protocol") != want:
        raise ValueError(f"--reuse {d}: its protocol {meta.get('protocol')} differs from this one {want}")
    if meta.get("dirty"):
        log.warning("--reuse %s: its runs were made with uncommitted changes on %s", d, commit)


def load_reusable(dirs: Sequence[Path], *, commit: str, protocol: Protocol) -> dict[RunKey, EpisodeResult]:
    """The finished runs of ``dirs`` by key; raises ``ValueError`` when a folder's runs come from another
    commit or protocol, or it has no ``run_meta.json``."""
    pool: dict[RunKey, EpisodeResult] = {}
    for d in dirs:
        check_meta(Path(d), commit=commit, protocol=protocol)
        for name in RESULT_FILES:
            path = Path(d) / name
            if path.exists():
                for r in read_jsonl(path):
                    if r.outcome != "error":
                        key = run_key(
                            r.config, r.world, r.goal, r.seed, edge_mask=r.edge_mask, smoothing=r.smoothing
                        )
                        pool.setdefault(key, r)
    return pool


def split_reused(
    specs: Sequence[EpisodeSpec], pool: dict[RunKey, EpisodeResult]
) -> tuple[dict[int, EpisodeResult], list[int]]:
    """``({spec index: reused result relabelled as that spec}, [indices still to run])``."""
    reused: dict[int, EpisodeResult] = {}
    todo: list[int] = []
    for k, s in enumerate(specs):
        r = pool.get(run_key(s.config, s.world, s.goal, s.seed, edge_mask=s.edge_mask, smoothing=s.smoothing))
        if r is None:
            todo.append(k)
        else:
            reused[k] = dataclasses.replace(
                r, label=s.label, run=s.run, edge_mask=s.edge_mask, smoothing=s.smoothing
            )
    return reused, todo
