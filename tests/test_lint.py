"""The code passes the project's ruff configuration (pyproject.toml) and repeats no block of code, so style
rules and the duplicate-code limit are enforced by CI."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PATHS = ["app", "stack", "tools", "tests", "scripts"]
#: Longest block of lines app/ and stack/ may repeat, comments aside (``make lint`` runs pylint's
#: duplicate-code check with the same limit).
MAX_DUPLICATE_LINES = 7


def _ruff() -> str:
    exe = Path(sys.executable).with_name("ruff")
    if exe.exists():
        return str(exe)
    found = shutil.which("ruff")
    if found is None:
        pytest.skip("ruff is not installed (it is in the test extra)")
    return found


def test_ruff_check_passes() -> None:
    out = subprocess.run([_ruff(), "check", *PATHS], check=False, cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_stack_never_imports_web_or_plotting_libraries() -> None:
    banned = ("fastapi", "uvicorn", "viser", "matplotlib")
    offenders = []
    for path in (ROOT / "stack").rglob("*.py"):
        for line in path.read_text().splitlines():
            words = line.strip().split()
            if len(words) >= 2 and words[0] in ("import", "from") and words[1].split(".")[0] in banned:
                offenders.append(f"{path.relative_to(ROOT)}: {line.strip()}")
    assert not offenders, offenders


def test_app_and_stack_repeat_no_block_of_code() -> None:
    symilar = pytest.importorskip("pylint.checkers.symilar", reason="pylint is in the test extra")
    checker = symilar.Symilar(min_lines=MAX_DUPLICATE_LINES + 1, ignore_comments=True)
    for path in sorted([*(ROOT / "app").rglob("*.py"), *(ROOT / "stack").rglob("*.py")]):
        with path.open(encoding="utf-8") as stream:
            checker.append_stream(str(path.relative_to(ROOT)), stream)
    repeats = [
        f"{n} lines at " + ", ".join(sorted(f"{lines.name}:{start}" for lines, start, _ in places))
        for n, places in checker._compute_sims()  # noqa: SLF001 - the checker's own findings, as data
    ]
    assert not repeats, repeats
