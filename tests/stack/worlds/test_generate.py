"""scripts/generate_worlds.py reproduces the committed world files from the shared paper data."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[3]


def _generator():
    spec = importlib.util.spec_from_file_location("generate_worlds", ROOT / "scripts" / "generate_worlds.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_generator_reproduces_the_committed_files(shared_data, tmp_path):
    _generator().main(shared_data / "paper_worlds" / "paper_worlds.json", tmp_path)
    committed = ROOT / "settings" / "worlds"
    for name in ("easy.yaml", "medium.yaml", "hard.yaml", "LICENSE"):
        assert (tmp_path / name).read_text() == (committed / name).read_text(), name
    np.testing.assert_array_equal(
        np.load(tmp_path / "hard_heightfield.npy"), np.load(committed / "hard_heightfield.npy")
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "LICENSE",
        "easy.yaml",
        "hard.yaml",
        "hard_heightfield.npy",
        "medium.yaml",
    ]
