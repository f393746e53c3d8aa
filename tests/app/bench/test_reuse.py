"""`bench --reuse`: finished runs are taken from another benchmark folder only when they are the same run."""

from __future__ import annotations

import dataclasses
import json

import pytest

from app.bench import session
from app.bench.reuse import META_FILE, load_reusable, run_key, split_reused, write_meta
from stack.bench import EpisodeResult, EpisodeSpec, Protocol


def _result(config: str, goal: str, seed: int, *, edge=None, smooth=None, label=None, run=0) -> EpisodeResult:
    return EpisodeResult(
        config=config,
        label=label or config,
        world="easy",
        goal=goal,
        run=run,
        seed=seed,
        goal_xy=(10.0, 0.0),
        start=(0.0, 0.0, 0.0),
        outcome="goal_reached",
        success=True,
        reason="",
        obstacle_id=None,
        path_length=12.5,
        reference_length=12.4,
        final_xy=(10.0, 0.1),
        final_distance=0.1,
        t_end=14.0,
        timeout_s=67.2,
        spl=0.99,
        spl_standard=0.99,
        dr=1.0,
        edge_mask=edge,
        smoothing=smooth,
    )


def _folder(tmp_path, results, *, commit="abc1234", protocol=None):
    d = tmp_path / "prev"
    d.mkdir()
    write_meta(d, commit=commit, dirty=False, protocol=protocol or Protocol())
    (d / "runs.jsonl").write_text("".join(r.to_json() + "\n" for r in results))
    return d


def test_the_preset_variant_is_the_same_run_as_the_explicit_on_on_variant():
    # real-params has the edge mask and the smoothing on: the ablation's (on, on) run is the plain mono run
    def key(seed, edge, smooth):
        return run_key("mono-stcd", "easy", "10m", seed, edge_mask=edge, smoothing=smooth)

    assert key(5, None, None) == key(5, True, True)
    assert key(5, None, None) != key(5, False, True)
    assert key(5, None, None) != key(6, None, None)


def test_split_takes_matching_runs_relabelled_and_leaves_the_rest(tmp_path):
    prev = _folder(tmp_path, [_result("mono-stcd", "10m", 11), _result("lidar-real-params", "10m", 11)])
    pool = load_reusable([prev], commit="abc1234", protocol=Protocol())
    specs = [
        EpisodeSpec("mono-stcd", "easy", "10m", 3, 11, True, True),  # = the plain mono run
        EpisodeSpec("mono-stcd", "easy", "10m", 3, 11, False, True),  # another variant: to run
        EpisodeSpec("mono-stcd", "easy", "10m", 4, 12, True, True),  # another seed: to run
    ]
    reused, todo = split_reused(specs, pool)
    assert todo == [1, 2] and list(reused) == [0]
    r = reused[0]
    assert (r.label, r.run, r.edge_mask, r.smoothing) == ("mono-stcd[edge=on,smooth=on]", 3, True, True)
    assert r.path_length == 12.5  # the run's own figures are kept


def test_another_commit_or_protocol_or_no_meta_is_refused(tmp_path):
    prev = _folder(tmp_path, [_result("mono-stcd", "10m", 11)])
    with pytest.raises(ValueError, match="commit abc1234, this is def5678"):
        load_reusable([prev], commit="def5678", protocol=Protocol())
    with pytest.raises(ValueError, match="protocol"):
        load_reusable([prev], commit="abc1234", protocol=Protocol(timeout_factor=1.0))
    (prev / META_FILE).unlink()
    with pytest.raises(ValueError, match="no run_meta.json"):
        load_reusable([prev], commit="abc1234", protocol=Protocol())


def test_failed_with_error_runs_are_run_again(tmp_path):
    broken = dataclasses.replace(_result("mono-stcd", "10m", 11), outcome="error", success=False)
    prev = _folder(tmp_path, [broken])
    assert load_reusable([prev], commit="abc1234", protocol=Protocol()) == {}


def test_benchmark_with_every_run_reused_drives_nothing_and_says_so(tmp_path, monkeypatch):
    monkeypatch.setenv("OFFROAD_NAV_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(session, "_git_commit", lambda: "abc1234")
    opts = session.BenchOptions(
        configs=["mono-stcd"], worlds=["easy"], goals=["10m"], runs=2, out=tmp_path / "out", figures=False
    )
    opts.progress = False
    specs = session.episode_specs(session.config_list(opts), opts.worlds, opts.goals, opts.runs, opts.seed)
    prev = _folder(tmp_path, [_result("mono-stcd", "10m", s.seed, run=s.run) for s in specs])
    opts.ablation, opts.reuse = True, [prev]  # the four variants: only (on, on) can come from prev

    ran: list[EpisodeSpec] = []

    def fake_run_specs(todo, **kw):
        ran.extend(todo)
        return [
            _result("mono-stcd", s.goal, s.seed, edge=s.edge_mask, smooth=s.smoothing, label=s.label)
            for s in todo
        ]

    monkeypatch.setattr(session, "run_specs", fake_run_specs)
    summary = session.run_benchmark(opts)
    assert len(ran) == 6 and all((s.edge_mask, s.smoothing) != (True, True) for s in ran)
    lines = [json.loads(x) for x in (opts.out / "runs.jsonl").read_text().splitlines()]
    assert len(lines) == 8 and summary["wall"]["episodes"] == 8
    assert "2 of the 8 runs were reused" in (opts.out / "report.md").read_text()
    assert json.loads((opts.out / META_FILE).read_text())["commit"] == "abc1234"
