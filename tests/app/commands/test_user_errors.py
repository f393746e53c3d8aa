"""Every command turns a user's mistake into one line on stderr naming it, and exit code 2."""

from __future__ import annotations

import pytest

from app.cli import main

EKF = "settings/localization/sim_gnss.yaml"


@pytest.fixture
def not_a_bag(tmp_path):
    p = tmp_path / "notes.txt"
    p.write_text("not a recording")
    return p


CASES = {
    "replay missing bag": (["replay", "{tmp}/nope.bag", "--ekf", EKF, "--out", "{tmp}/t.csv"], "nope.bag"),
    "replay missing ekf": (
        ["replay", "{tmp}/nope.bag", "--ekf", "{tmp}/x.yaml", "--out", "{tmp}/t.csv"],
        "x.yaml",
    ),
    "replay not a bag": (["replay", "{tmp}/notes.txt", "--ekf", EKF, "--out", "{tmp}/t.csv"], "notes.txt"),
    "replay bad ekf": (
        ["replay", "{tmp}/notes.txt", "--ekf", "{tmp}/notes.txt", "--out", "{tmp}/t.csv"],
        "notes",
    ),
    "serve unknown world": (["serve", "--world", "nope"], "nope"),
    "serve device world": (["serve", "--world", "/dev/zero"], "/dev/zero"),
    "serve folder world": (["serve", "--world", "{tmp}"], "not a regular file"),
    "serve unknown preset": (["serve", "--preset", "nope"], "nope"),
    "serve missing tls file": (["serve", "--tls-cert", "nope", "--tls-key", "{tmp}/k.pem"], "nope"),
    "serve tls cert without key": (["serve", "--tls-cert", "{tmp}/notes.txt"], "--tls-key"),
    "serve network without weights": (["serve", "--depth-model", "depth_anything_v2"], "model_path"),
    "bench unknown world": (["bench", "--worlds", "nope", "--out", "{tmp}/b", "--no-progress"], "nope"),
    "bench unknown config": (["bench", "--configs", "nope", "--out", "{tmp}/b", "--no-progress"], "nope"),
    "bench unknown goal": (["bench", "--worlds", "easy", "--goals", "99m", "--out", "{tmp}/b"], "99m"),
    "bench report of nothing": (["bench", "--report-only", "{tmp}/none"], "none"),
    "bench bad number": (["bench", "--runs", "many"], "many"),
    "perf unknown benchmark": (["perf", "nope"], "nope"),
    "perf unknown fault": (["perf", "faults", "--faults", "nope"], "nope"),
    "model missing dir": (
        ["model", "export-onnx", "--model-dir", "{tmp}/nope", "--out", "{tmp}/m.onnx"],
        "nope",
    ),
    "world unknown": (["world", "show", "nope", "--out", "{tmp}/w.png"], "nope"),
    "unknown command": (["fly"], "fly"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_user_mistake_is_one_line_and_exit_2(case, tmp_path, not_a_bag, capsys):
    argv, named = CASES[case]
    argv = [a.format(tmp=tmp_path) for a in argv]
    try:
        rc = main(["--log-level", "WARNING", *argv])
    except SystemExit as exit_:  # argparse's own errors
        rc = exit_.code
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert rc == 2, err
    assert len(lines) == 1, err
    assert "Traceback" not in err and "error" in lines[0] and named in lines[0]
