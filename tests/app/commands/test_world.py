"""`offroad-nav world list | show` through the CLI entry point."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from app.cli import main

EXAMPLE = Path(__file__).resolve().parents[3] / "settings" / "worlds" / "examples" / "clearing.yaml"


def test_world_list_names_and_counts(capsys):
    assert main(["world", "list"]) == 0
    out = capsys.readouterr().out
    assert [line.split()[0] for line in out.splitlines() if not line.startswith(" ")] == [
        "easy",
        "hard",
        "medium",
    ]
    assert "81 cubes, 4 walls" in out
    assert "74 trees (42 with trunk collider), 25 rocks, 4 walls" in out
    assert (
        "heightfield 225x166, -1.50..+1.50 m; 43 trees (43 with trunk collider), 32 rocks, 4 walls, 17 grass"
        in out
    )


def test_world_show_hard_writes_a_coloured_png(tmp_path, capsys):
    out = tmp_path / "figs" / "hard.png"
    assert main(["world", "show", "hard", "--out", str(out), "--dpi", "40"]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    img = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert img.shape[0] > 200 and img.shape[1] > 300
    # The terrain colour map and the grass make a colourful picture, not a blank one.
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 500


def test_world_show_by_path_without_goals(tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    assert main(["world", "show", str(EXAMPLE), "--out", str(a), "--dpi", "40"]) == 0
    assert main(["world", "show", str(EXAMPLE), "--out", str(b), "--dpi", "40", "--no-goals"]) == 0
    ia, ib = (np.asarray(Image.open(p).convert("RGB")) for p in (a, b))
    assert ia.shape == ib.shape and not np.array_equal(ia, ib)


def test_world_show_errors(tmp_path, capsys):
    assert main(["world", "show", "atlantis", "--out", str(tmp_path / "x.png")]) == 2
    assert "unknown world 'atlantis'" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "name: bad\nterrain: {kind: flat, extent: [0, 1, 0, 1]}\nobstacles: [{kind: cube, id: c}]\n"
    )
    assert main(["world", "show", str(bad), "--out", str(tmp_path / "x.png")]) == 2
    assert "obstacles.0.x (id 'c'): Field required" in capsys.readouterr().err
    assert main(["world", "show", "easy", "--only", "99m", "--out", str(tmp_path / "x.png")]) == 2
    assert not (tmp_path / "x.png").exists()


def test_world_generate_writes_a_world_that_show_draws(tmp_path, capsys):
    out = tmp_path / "w" / "hills.yaml"
    args = ["world", "generate", "--family", "rolling", "--seed", "2", "--out", str(out)]
    assert main([*args, "--param", "amplitude=1.2", "--param", "wavelength=12"]) == 0
    assert f"wrote {out}: rolling world from seed 2" in capsys.readouterr().out
    assert (tmp_path / "w" / "hills_heightfield.npy").exists()
    assert main(["world", "show", str(out), "--out", str(tmp_path / "hills.png"), "--dpi", "40"]) == 0


def test_world_generate_errors(tmp_path, capsys):
    out = str(tmp_path / "x.yaml")
    assert main(["world", "generate", "--family", "gates", "--out", out, "--param", "gap_width=9"]) == 2
    assert "gap_width=9 out of range [2.6, 3.8]" in capsys.readouterr().err
    assert main(["world", "generate", "--family", "gates", "--out", out, "--param", "gap_width"]) == 2
    assert "expected NAME=NUMBER" in capsys.readouterr().err
    assert not (tmp_path / "x.yaml").exists()
