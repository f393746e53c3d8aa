"""The code passes the project's ruff configuration (pyproject.toml), so style rules are enforced by CI."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PATHS = ["app", "stack", "tests", "scripts"]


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
