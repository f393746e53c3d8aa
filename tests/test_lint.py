"""The code passes the project's ruff configuration (pyproject.toml) and repeats no block of code, so style
rules and the duplicate-code limit are enforced by CI."""

from __future__ import annotations

import ast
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
#: Longest function app/ and stack/ may hold, from its ``def`` line to the end of its body.
MAX_FUNCTION_LINES = 80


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
    checker = symilar.Symilar(min_lines=MAX_DUPLICATE_LINES + 1, ignore_comments=True, ignore_imports=True)
    for path in sorted([*(ROOT / "app").rglob("*.py"), *(ROOT / "stack").rglob("*.py")]):
        with path.open(encoding="utf-8") as stream:
            checker.append_stream(str(path.relative_to(ROOT)), stream)
    repeats = [
        f"{n} lines at " + ", ".join(sorted(f"{lines.name}:{start}" for lines, start, _ in places))
        for n, places in checker._compute_sims()  # noqa: SLF001 - the checker's own findings, as data
    ]
    assert not repeats, repeats


def _function_lengths(path: Path, root: Path = ROOT) -> list[tuple[int, str]]:
    """(lines from ``def`` to the end of the body, ``path::name``) of each function and method in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    return [
        (node.end_lineno - node.lineno + 1, f"{path.relative_to(root)}::{node.name}")
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
    ]


def test_no_function_in_app_or_stack_is_longer_than_the_limit() -> None:
    files = [*(ROOT / "app").rglob("*.py"), *(ROOT / "stack").rglob("*.py")]
    lengths = [n for path in files for n in _function_lengths(path)]
    assert len(lengths) > 500  # the walk saw the tree
    too_long = sorted((n, name) for n, name in lengths if n > MAX_FUNCTION_LINES)
    assert not too_long, f"functions over {MAX_FUNCTION_LINES} lines: {too_long}"


def test_function_length_counts_from_def_to_the_end_of_the_body(tmp_path: Path) -> None:
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    src = tmp_path / "long.py"
    src.write_text(f"def long():\n{body}\n\n\nclass C:\n    async def short(self):\n        return 1\n")
    sizes = {name.split("::")[1]: n for n, name in _function_lengths(src, tmp_path)}
    assert sizes == {"long": MAX_FUNCTION_LINES + 1, "short": 2}

