"""Report tables, summary and figures from hand-made records (no simulation)."""

from __future__ import annotations

import io

import numpy as np
import pytest

from app.bench import ProgressBar, save_run_figures, write_report
from app.bench.report import table_i, table_iv
from stack.bench import EpisodeResult, OraclePath, summarize
from stack.worlds import load_world


def _rec(label="lidar-real-params", world="easy", goal="10m", *, run=0, success=True, length=12.0, **kw):
    config = kw.pop("config", label.split("[")[0])
    outcome = kw.pop("outcome", "goal_reached" if success else "collision")
    return EpisodeResult(
        config=config,
        label=label,
        world=world,
        goal=goal,
        run=run,
        seed=run,
        goal_xy=(10.73, -6.22),
        start=(0.0, 0.0, 0.0),
        outcome=outcome,
        success=success,
        reason=kw.pop("reason", "" if success else "collision with cube_Cube_3"),
        obstacle_id=None if success else "cube_Cube_3",
        path_length=length,
        reference_length=12.0,
        final_xy=(10.0, -6.0),
        final_distance=0.5 if success else 5.0,
        t_end=10.0,
        timeout_s=66.0,
        spl=12.0 / length if success else 0.0,
        spl_standard=min(1.0, 12.0 / length) if success else 0.0,
        dr=1.0 if success else kw.pop("dr", 0.5),
        trajectory=[[0.0, 0.0, 0.0], [5.0, 5.0, -3.0], [10.0, 10.0, -6.0]],
        wall={"total_s": 3.0, "sim_per_wall": 3.3, "source_s": 1.0},
        **kw,
    )


def test_summary_and_table_i_hand_computed():
    recs = [
        _rec(run=0, length=12.0),
        _rec(run=1, length=15.0),
        _rec(run=2, success=False, dr=0.25),
        _rec(run=3, length=10.0),  # shorter than l*: paper SPL 1.2, standard 1.0
        _rec(world="medium", run=0, length=24.0),
    ]
    s = summarize(recs)
    easy = next(c for c in s["cells"] if c["world"] == "easy")
    assert easy["sr"] == pytest.approx(0.75)
    assert easy["spl"] == pytest.approx(round((1.0 + 0.8 + 0.0 + 1.2) / 4, 4))
    assert easy["spl_standard"] == pytest.approx(round((1.0 + 0.8 + 0.0 + 1.0) / 4, 4))
    assert easy["dr"] == pytest.approx((1 + 1 + 0.25 + 1) / 4)
    assert easy["outcomes"] == {"collision": 1, "goal_reached": 3}
    assert easy["failures"][0]["run"] == 2
    avg = s["by_goal"][0]
    assert avg["sr"] == pytest.approx((0.75 + 1.0) / 2)  # unweighted over worlds
    lines = table_i(s)
    row = next(line for line in lines if line.startswith("| 10m | lidar-real-params"))
    assert "0.75 / 0.75 / 0.81" in row  # easy cell: SR / SPL / DR
    assert "0.70 / 0.47 / 0.87" in row  # the paper's average beside ours


def test_table_iv_needs_all_four_variants():
    labels = {
        (False, False): "mono-stcd[edge=off,smooth=off]",
        (False, True): "mono-stcd[edge=off,smooth=on]",
        (True, False): "mono-stcd[edge=on,smooth=off]",
        (True, True): "mono-stcd[edge=on,smooth=on]",
    }
    recs = [
        _rec(label=lab, config="mono-stcd", edge_mask=e, smoothing=sm, length=12.0 / (0.5 + 0.1 * k))
        for k, ((e, sm), lab) in enumerate(labels.items())
    ]
    assert table_iv(recs[:3], summarize(recs[:3])) is None
    lines = table_iv(recs, summarize(recs))
    assert lines is not None and len(lines) == 6
    assert lines[2].startswith("| off | off | 0.50 |") and lines[2].endswith("| 0.39 |")
    assert lines[5].startswith("| on | on | 0.80 |") and lines[5].endswith("| 0.58 |")


def test_report_and_figures(tmp_path):
    recs = [_rec(run=0), _rec(run=1, success=False), _rec(goal="20m", run=0, outcome="abort", success=False)]
    world = load_world("easy")
    refs = {
        ("easy", g): OraclePath(
            np.array([[0.0, 0.0], [world.spec.goals[g].x, world.spec.goals[g].y]]), 12.0, 12.2, "k"
        )
        for g in ("10m", "20m")
    }
    figs = save_run_figures(recs, {"easy": world}, refs, tmp_path)
    assert [f.name for f in figs] == ["fig_easy_lidar-real-params.png"]
    assert figs[0].stat().st_size > 10_000
    text = write_report(recs, summarize(recs), {"easy": world}, refs, figures=[f.name for f in figs])
    assert "## Table I" in text and "Table IV" not in text
    assert "collision: collision with cube" in text  # failure class
    assert "| lidar-real-params | collision | 1 | the footprint touched" in text  # cause, in user terms
    assert "| lidar-real-params | other | 1 | – |" in text
    assert "| 13.94 |" in text  # the paper's hand-drawn easy 10 m length beside ours
    assert "fig_easy_lidar-real-params.png" in text


def test_progress_bar_eta():
    buf = io.StringIO()
    bar = ProgressBar(4, stream=buf)
    bar.update(0, "start")
    bar.update(2, "half")
    text = buf.getvalue().splitlines()
    assert len(text) == 2  # not a terminal: one line per update, no carriage returns
    assert "0/4" in text[0] and "<?" in text[0] and "start" in text[0]
    assert "2/4" in text[1] and " 50%" in text[1] and "half" in text[1] and "<?" not in text[1]


def test_progress_bar_eta_counts_only_fresh_items_in_the_rate(monkeypatch):
    clock = iter([0.0, 0.0, 60.0])  # bar created at 0; first line at 0; the fresh item done at 60 s
    monkeypatch.setattr("app.bench.progress.time.perf_counter", lambda: next(clock))
    buf = io.StringIO()
    bar = ProgressBar(10, stream=buf, already=8)
    bar.update(8, "reused")
    bar.update(9, "one fresh run in 60 s")
    first, second = buf.getvalue().splitlines()
    assert "8/10" in first and "<?" in first
    assert "9/10" in second and "[01:00<01:00" in second  # 60 s per fresh run, one left (not 60/9 s)


def test_a_rebuilt_report_names_the_commit_the_runs_were_made_at(tmp_path):
    """The report's commit is the one in run_meta.json (written when the runs started), not the checkout's
    at the time the report is written."""
    from app.bench.reuse import write_meta
    from app.bench.session import report_from
    from stack.bench import Protocol

    (tmp_path / "runs.jsonl").write_text(_rec(run=0).to_json() + "\n")
    write_meta(tmp_path, commit="abc1234", dirty=False, protocol=Protocol())
    report_from(tmp_path, figures=False)
    assert "Commit abc1234;" in (tmp_path / "report.md").read_text()


def _mq(lethal, false, seen, missed):
    return {
        "lethal_cells": lethal,
        "false_lethal_cells": false,
        "seen_obstacle_cells": seen,
        "missed_obstacle_cells": missed,
        "samples": 10,
    }


def test_map_quality_is_pooled_per_configuration_and_world():
    recs = [
        _rec(run=0, map_quality=_mq(100, 10, 50, 5)),
        _rec(run=1, map_quality=_mq(300, 0, 150, 45)),
        _rec(world="medium", run=0, map_quality=_mq(100, 40, 0, 0)),
        _rec(label="mono-stcd", run=0),  # a record written before the figures existed
    ]
    s = summarize(recs)
    rows = {(r["label"], r["world"]): r for r in s["map_quality"]}
    assert set(rows) == {
        ("lidar-real-params", None),
        ("lidar-real-params", "easy"),
        ("lidar-real-params", "medium"),
    }
    # pooled cell counts, not a mean of the episodes' fractions (which would give 0.05 and 0.2)
    easy = rows[("lidar-real-params", "easy")]
    assert easy["false_lethal_frac"] == pytest.approx(10 / 400) and easy[
        "missed_obstacle_frac"
    ] == pytest.approx(0.25)
    both = rows[("lidar-real-params", None)]
    assert (both["episodes"], both["lethal_cells"], both["false_lethal_cells"]) == (3, 500, 50)
    assert rows[("lidar-real-params", "medium")]["missed_obstacle_frac"] is None  # no obstacle seen there
    text = write_report(recs, s, {w: load_world(w) for w in ("easy", "medium")}, {})
    assert "## Map quality" in text and "| lidar-real-params | all | 3 | 500 | 0.100 | 200 | 0.250 |" in text
