"""python -m tools.phantoms: the attribution over perf perception's frames, through its entry point."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tools import phantoms

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def result(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("phantoms") / "phantoms.json"
    argv = ["--quick", "--no-network", "--worlds", "medium", "--calib-seeds", "1", "--dilations", "30"]
    assert phantoms.main([*argv, "--out", str(out)]) == 0
    return json.loads(out.read_text())


def test_every_phantom_has_one_surface_and_one_edge_band(result):
    sob = result["detectors"]["sobel"]
    before, after = sob["phantom_points"]["unmasked"], sob["phantom_points"]["masked"]
    assert before > after > 0
    for split in ("phantom_surfaces", "phantom_edge_bands"):
        assert sum(v["unmasked"] for v in sob[split].values()) == before
        assert sum(v["masked"] for v in sob[split].values()) == after
        assert np.isclose(sum(v["share"] for v in sob[split].values()), 1.0)
    # every phantom has one cause
    assert sum(v["unmasked"] for v in sob["phantom_causes"].values()) == before
    bands = sob["phantom_edge_bands"]
    # the mask acts at the borders: it removes far more of the points next to a true discontinuity
    assert bands["0-4px"]["points_removed_frac"] > 0.2
    assert bands[">12px"]["points_removed_frac"] < 0.02
    assert np.isclose(sob["phantom_removed_bound_12px"], 1 - bands[">12px"]["share"])
    assert result["per_world"]["medium"]["detectors"]["sobel"]["phantom_points"] == sob["phantom_points"]


def test_a_wider_mask_removes_more_phantoms_and_more_obstacle_points(result):
    sob, wide = result["detectors"]["sobel"], result["detectors"]["sobel_d30"]
    assert wide["phantom_removed_frac"] > sob["phantom_removed_frac"]
    assert wide["obstacle_kept_frac"] < sob["obstacle_kept_frac"] - 0.1
    text = phantoms.format_text(result)
    assert "30 px: phantoms removed" in text and "where the sobel pair's phantoms lie" in text


def test_dilation_radii_beyond_the_mask_limit_are_refused(capsys):
    with pytest.raises(SystemExit) as exc:
        phantoms.build_parser().parse_args(["--dilations", "6,31"])
    assert exc.value.code == 2
    assert "0..30" in capsys.readouterr().err


def test_the_module_runs_as_a_script():
    out = subprocess.run(
        [sys.executable, "-m", "tools.phantoms", "--help"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    assert out.returncode == 0 and "--dilations" in out.stdout


def test_tools_are_not_installed_with_the_product():
    import fnmatch
    import tomllib

    find = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]["find"]
    for package in ("tools", "tools.phantoms", "tools.attribution"):
        assert not any(fnmatch.fnmatch(package, pattern) for pattern in find["include"]), package
    assert all(any(fnmatch.fnmatch(p, pat) for pat in find["include"]) for p in ("app", "stack.core"))
