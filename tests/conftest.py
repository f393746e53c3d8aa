"""Shared fixtures: the project root and the shared data folder (tests using it skip when absent)."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _shared_data() -> Path:
    """``shared/data`` beside the clone (CI's layout); from a git worktree, beside its main checkout."""
    beside = ROOT.parent / "shared" / "data"
    git = ROOT / ".git"
    if beside.is_dir() or not git.is_file():
        return beside
    # a worktree's .git file reads "gitdir: <main>/.git/worktrees/<name>"
    gitdir = Path(git.read_text().partition("gitdir:")[2].strip())
    main = gitdir.parents[2] if gitdir.parent.name == "worktrees" else ROOT
    return main.parent / "shared" / "data"


SHARED_DATA = _shared_data()


@pytest.fixture
def shared_data() -> Path:
    """``../shared/data`` beside the clone; skips the test with a reason when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"shared data not found at {SHARED_DATA} (only CI and developer machines have it)")
    return SHARED_DATA


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--pressure",
        action="store_true",
        help="also run the tests that load every core with busy processes (`make test-pressure`)",
    )


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Tests marked ``pressure`` load every core with busy processes beside a live service for a minute or
    more: they measure this machine rather than the code when anything else runs, so the suite leaves them
    out unless ``--pressure`` asks for them."""
    if config.getoption("--pressure"):
        return
    skip = pytest.mark.skip(reason="loads every core: run with --pressure (make test-pressure)")
    for item in items:
        if "pressure" in item.keywords:
            item.add_marker(skip)
