"""`offroad-nav sweep`: the search space, its refusals, a tiny sweep end to end (records, report, heat map,
the best point as a preset the service loads) and its resumption."""

from __future__ import annotations

import json

import pytest

from app.bench.grid import SweepError, SweepParam, check_params, grid_points, parse_param, random_points
from app.bench.sweep import SweepOptions, read_sweep, run_sweep
from app.bench.sweep_report import Row, best_rows, save_heatmap
from app.cli import main
from app.service.presets import resolve_preset
from stack.bench import Protocol, deterministic_line, stack_config
from stack.config import load_preset
from tests.app.api.conftest import AUTH
from tests.app.api.test_persistence import service

#: a few simulated seconds per episode: enough to drive, and a faster speed limit gets farther
SHORT = Protocol(timeout_factor=0.0, timeout_margin_s=3.0)


def test_values_and_list_values_parse_and_the_grid_varies_the_first_key_slowest():
    a = parse_param("ground.csf.rigidness=1,2,3")
    b = parse_param("mapping.costmap.thresholds=[0.25],[0.3, 0.5]")
    assert a == SweepParam("ground.csf.rigidness", (1, 2, 3))
    assert b.values == ([0.25], [0.3, 0.5])
    pts = grid_points([a, b])
    assert len(pts) == 6 and pts[0] == {"ground.csf.rigidness": 1, "mapping.costmap.thresholds": [0.25]}
    assert pts[1]["mapping.costmap.thresholds"] == [0.3, 0.5] and pts[2]["ground.csf.rigidness"] == 2
    base = stack_config("lidar-real-params", "easy")
    check_params([a, b], [base])
    drawn = random_points([a, b], 4, 3, base)
    assert len(drawn) == 4 and all(p in pts for p in drawn) and drawn == random_points([a, b], 4, 3, base)
    span = parse_param("ground.csf.class_threshold=0.02..0.2")
    values = [p["ground.csf.class_threshold"] for p in random_points([span], 5, 0, base)]
    assert len(set(values)) == 5 and all(0.02 <= v <= 0.2 for v in values)
    with pytest.raises(SweepError, match="needs --random"):
        grid_points([span])


@pytest.mark.parametrize(
    ("arg", "message"),
    [
        ("ground.csf.stiffness=1,2", "ground.csf.stiffness: not a tunable parameter"),
        ("safety.require_arm=true", "safety.require_arm: not a tunable parameter"),
        ("robot.width=1.0", "robot.width: not a tunable parameter"),
        ("ground.csf.rigidness=1,99", "ground.csf.rigidness=99"),
        ("mapping.costmap.thresholds=[0.5, 0.2]", "mapping.costmap.thresholds"),
        ("planning.local.kind=teb,dwa", "planning.local.kind=dwa"),
        ("ground.csf.rigidness", "expected KEY=V1,V2"),
        ("ground.csf.rigidness=1,,2", "ground.csf.rigidness: an empty value"),
    ],
)
def test_unknown_keys_and_bad_values_are_refused_naming_the_key(arg, message, capsys, tmp_path):
    with pytest.raises(SweepError, match=message.replace("[", r"\[")):
        check_params([parse_param(arg)], [stack_config("lidar-real-params", "easy")])
    code = main(["sweep", "--param", arg, "--out", str(tmp_path / "s"), "--no-progress"])
    assert code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "s").exists()  # refused before anything ran or was written


def test_the_heat_map_has_a_row_of_panels_per_value_of_a_third_key(tmp_path):
    rows = [
        Row(k, {"a": a, "b": b, "c": c}, "lidar-real-params", "lidar-real-params", 1, a / 2, b / 4, c / 2)
        for k, (a, b, c) in enumerate((a, b, c) for a in (1, 2) for b in (1, 2, 3) for c in (0, 1))
    ]
    path = save_heatmap(rows, ["a", "b", "c"], tmp_path / "h.png")
    from matplotlib.image import imread

    img = imread(path)
    assert img.shape[0] > img.shape[1] * 0.4  # two panel rows, not one
    assert best_rows(rows)[0].point == {"a": 2, "b": 3, "c": 1}


@pytest.mark.timeout(200)
def test_a_tiny_sweep_writes_records_report_heat_map_and_a_preset_and_resumes(tmp_path):
    opts = SweepOptions(
        params=[parse_param("planning.teb.max_vel_x=0.3,1.2")],
        configs=["lidar-real-params"],
        worlds=["easy"],
        goals=["10m"],
        runs=1,
        out=tmp_path / "s",
        protocol=SHORT,
        progress=False,
        presets_dir=tmp_path / "presets",
        preset_name="tiny",
    )
    result = run_sweep(opts)
    runs = read_sweep(tmp_path / "s" / "sweep.jsonl")
    assert [r.point for r in runs] == [{"planning.teb.max_vel_x": 0.3}, {"planning.teb.max_vel_x": 1.2}]
    assert runs[0].result.seed == runs[1].result.seed  # the same episode at both points
    slow, fast = (r.result for r in runs)
    assert fast.path_length > slow.path_length + 0.3  # the point's parameter reached the planner
    best = result["best"]
    assert best.point == {"planning.teb.max_vel_x": 1.2} and best.dr > 0
    report = (tmp_path / "s" / "report.md").read_text()
    table = [line for line in report.splitlines() if line.startswith("| 1 |") or line.startswith("| 2 |")]
    assert table[0].startswith("| 1 | 1.2 |") and table[1].startswith("| 2 | 0.3 |")
    assert (tmp_path / "s" / "heatmap.png").stat().st_size > 5000 and "![heat map](heatmap.png)" in report
    # the best point is a user preset that serve --preset and POST /params/preset load
    path = resolve_preset("tiny", tmp_path / "presets")
    assert load_preset(path, world="easy").planning.teb.max_vel_x == 1.2
    with service(tmp_path) as (client, _):
        assert client.post("/params/preset", json={"name": "tiny"}, headers=AUTH).status_code == 200
        assert client.get("/params").json()["values"]["planning.teb.max_vel_x"] == 1.2
    # resumed: every run reused, the same records
    opts.out, opts.reuse = tmp_path / "again", [tmp_path / "s"]
    again = run_sweep(opts)
    assert again["episodes"] == 2 and again["wall_s"] < 5.0
    lines = (tmp_path / "again" / "sweep.jsonl").read_text().splitlines()
    first = (tmp_path / "s" / "sweep.jsonl").read_text().splitlines()
    assert [deterministic_line(x) for x in lines] == [deterministic_line(x) for x in first]
    assert json.loads(lines[0])["point_index"] == 0
