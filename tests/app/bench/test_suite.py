"""The generated suite: its worlds written beside the results, and the report's table per family."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from app.bench.report import write_report
from app.bench.suite import family_sections, generated_suite
from stack.bench import OraclePath, summarize
from stack.worlds import load_world
from tests.app.bench.test_report import _rec


def test_generated_suite_writes_the_families_in_turn_and_the_same_files_again(tmp_path):
    paths = generated_suite(tmp_path / "a", 2, 3)
    assert [p.rsplit("/", 1)[-1] for p in paths] == ["forest-3000.yaml", "gates-3001.yaml"]
    worlds = [load_world(p) for p in paths]
    assert [w.spec.generator.family for w in worlds] == ["forest", "gates"]
    assert [w.spec.generator.requested_seed for w in worlds] == [3000, 3001]
    again = generated_suite(tmp_path / "b", 2, 3)
    assert [open(p, "rb").read() for p in paths] == [open(p, "rb").read() for p in again]


def test_generated_suite_refuses_bad_sizes(tmp_path):
    with pytest.raises(ValueError, match="--suite-worlds must be 1..1000"):
        generated_suite(tmp_path, 0, 0)
    with pytest.raises(ValueError, match="--suite-seed must be >= 0"):
        generated_suite(tmp_path, 1, -1)


def test_the_report_has_a_table_i_per_family(tmp_path):
    forest, gates = generated_suite(tmp_path, 2, 0)
    worlds = {w: load_world(w) for w in (forest, gates, "easy")}
    results = [
        _rec(world=forest, goal="10m", run=0, success=True, length=12.0),
        _rec(world=forest, goal="10m", run=1, success=False, outcome="collision"),
        _rec(world=gates, goal="10m", run=0, success=False, outcome="collision"),
        _rec(world="easy", goal="10m", run=0, success=True, length=12.0),
    ]
    lines = family_sections(results, worlds)
    text = "\n".join(lines)
    assert "### Family `forest` (1 worlds)" in text and "### Family `gates` (1 worlds)" in text
    assert "easy" not in text  # a paper world is in no family
    forest_row = next(line for line in lines if line.startswith("| 10m |"))  # the first family: forest
    assert "| 0.50 / 0.50 / 0.75 | **0.50 / 0.50 / 0.75** |" in forest_row
    report = write_report(results, summarize(results), worlds, {})
    assert "## Table I per family of generated worlds" in report
    assert family_sections(results[3:], worlds) == []


def test_a_benchmark_on_user_worlds_names_them_and_leaves_out_the_papers_columns(tmp_path):
    forest, gates = generated_suite(tmp_path, 2, 0)
    worlds = {w: load_world(w) for w in (forest, gates)}
    results = [
        _rec(world=forest, goal="10m", run=0, success=True, length=12.0),
        _rec(world=gates, goal="10m", run=0, success=False, outcome="collision"),
    ]
    refs = {(w, "10m"): OraclePath(np.array([[0.0, 0.0], [10.0, 0.0]]), 12.0, 12.2, "k") for w in worlds}
    report = write_report(results, summarize(results), worlds, refs)
    names = [worlds[forest].name, worlds[gates].name]
    table = report.split("## Table I: SR / SPL / DR")[1].split("Standard SPL")[0]
    head = next(line for line in table.splitlines() if line.startswith("| goal |"))
    assert head == f"| goal | configuration | {names[0]} | {names[1]} | average (ours) |"
    assert "paper" not in head and "0.70 / 0.47 / 0.87" not in report  # no paper average for these worlds
    assert "paper's ℓ*" not in report and str(tmp_path) not in report.split("## Trajectories")[0]
    assert f"| {names[1]} | 10m | 0 |" in report  # the failure list names the world too
    # the paper's own worlds keep the comparison, and a user's copy of one of them does not
    easy = load_world("easy")
    paper_report = write_report(results[:1], summarize(results[:1]), {forest: easy}, {})
    assert "average (paper)" in paper_report
    copy = tmp_path / "mine" / "easy.yaml"
    copy.parent.mkdir()
    copy.write_text(Path(easy.path).read_text())
    assert "average (paper)" not in write_report(
        results[:1], summarize(results[:1]), {forest: load_world(copy)}, {}
    )
