"""The CSF benchmark's own parts: alternating timing and one small run against the authors' filter."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from app.perf import csf as perf_csf

ROOT = Path(__file__).resolve().parents[3]


def test_timed_pair_runs_two_rounds_of_blocks_then_alternates():
    order: list[str] = []
    got = perf_csf._timed_pair(lambda: order.append("ours") or 1, lambda: order.append("ref") or 2, 3)
    blocks = ["ours"] * 3 + ["ref"] * 3
    assert order == blocks + blocks + ["ours", "ref"] * 3
    assert (got.ours_result, got.reference_result) == (1, 2)
    assert got.ours_ms >= 0.0 and got.reference_ms >= 0.0 and got.interleaved_ratio > 0.0
    order.clear()
    assert (
        perf_csf._timed_pair(
            lambda: order.append("o"), lambda: order.append("r"), 1, interleave=False
        ).interleaved_ratio
        is None
    )
    assert order == ["o", "r", "o", "r"]


def test_a_small_run_agrees_with_the_reference_and_reports_every_key():
    """In its own process: CSF's OpenMP runtime reads its thread count once, when first imported, and the
    reference's racy two-thread spring loop agrees only ~93 % with its one-thread result."""
    if importlib.util.find_spec("CSF") is None:
        pytest.skip("the authors' cloth-simulation-filter (a test dependency) is not installed")
    cmd = [sys.executable, "-m", "app.cli", "perf", "csf", "--json", "--sets", "sim",
           "--presets", "real-params", "--scans-per-world", "1", "--repeats", "1"]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=240, check=True, cwd=ROOT)
    result = json.loads(done.stdout)
    sim = result["real-params"]["sim"]
    assert sim["clouds"] == 3
    assert sim["agreement"] >= 0.99
    assert sim["ours_total_error"] == pytest.approx(sim["reference_total_error"], abs=0.01)
    assert (
        sim["ours_ms"] > 0
        and sim["reference_ms"] > 0
        and sim["speedup"] > 0
        and sim["speedup_interleaved"] > 0
    )
    assert result["settings"]["reference_threads"] == 1
