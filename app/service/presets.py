"""User presets: the live params saved under a name in a folder of the user's, loaded like the built-in
ones (``POST /params/preset``, ``serve --preset NAME``)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import yaml

from app.service.state import write_atomic
from stack.config import StackConfig, list_presets

NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$")


def default_presets_dir() -> Path:
    """``$XDG_CONFIG_HOME/offroad-nav/presets``, else ``~/.config/offroad-nav/presets``."""
    base = os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config"
    return Path(base) / "offroad-nav" / "presets"


def user_presets(folder: Path | None) -> list[str]:
    """Names of the user presets in ``folder`` (none when it is None or missing)."""
    if folder is None or not folder.is_dir():
        return []
    return sorted(p.stem for p in folder.glob("*.yaml") if NAME_RE.match(p.stem) and p.is_file())


def all_presets(folder: Path | None) -> list[str]:
    """Built-in presets, then the user's."""
    builtin = list_presets()
    return builtin + [n for n in user_presets(folder) if n not in builtin]


def resolve_preset(name: str, folder: Path | None) -> str | Path:
    """A built-in preset's name as is, a user preset's file path; ``FileNotFoundError`` naming it."""
    if name in list_presets():
        return name
    if NAME_RE.match(name) and name in user_presets(folder):
        return folder / f"{name}.yaml"
    raise FileNotFoundError(f"no preset {name!r} (known: {', '.join(all_presets(folder))})")


def save_preset(
    name: str, config: StackConfig, folder: Path, *, note: str = "saved from live params"
) -> Path:
    """Write ``config`` (every section, nested as the built-in presets are) as user preset ``name``;
    ``note`` goes in the file's first comment line (where the values come from).

    ``ValueError`` for a name that is not letters, digits, ``-``, ``_`` or that a built-in preset has.
    """
    if not NAME_RE.match(name):
        raise ValueError(f"preset name {name!r}: letters, digits, '-' and '_' only (at most 64)")
    if name in list_presets():
        raise ValueError(f"preset name {name!r} is a built-in preset")
    data = config.model_dump(mode="json", exclude={"name", "source"})  # the source is chosen at start
    path = folder / f"{name}.yaml"
    write_atomic(path, f"# offroad-nav user preset {name!r} ({note})\n" + yaml.safe_dump(data))
    return path
