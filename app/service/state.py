"""The service's state file: live params and mode saved on every accepted change (write-and-rename, so a
crash never leaves half a file) and restored at the next start."""

from __future__ import annotations

import json
import logging
import os
import tempfile
from pathlib import Path
from typing import Any

from stack.config import ParamError, StackConfig, apply_params, tunables
from stack.runtime import NavStack

log = logging.getLogger(__name__)

STATE_ENV = "OFFROAD_NAV_STATE"
STATE_VERSION = 1


def user_state_dir() -> Path:
    """``$XDG_STATE_HOME/offroad-nav``, else ``~/.local/state/offroad-nav``."""
    base = os.environ.get("XDG_STATE_HOME") or Path.home() / ".local" / "state"
    return Path(base) / "offroad-nav"


def default_state_file() -> Path:
    """``$OFFROAD_NAV_STATE``, else ``state.json`` in :func:`user_state_dir`."""
    return Path(os.environ.get(STATE_ENV) or user_state_dir() / "state.json")


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to a temporary file beside ``path``, flush it to disk, then rename it over ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def state_of(config: StackConfig) -> dict[str, Any]:
    """What the state file holds: the preset's name and every tunable's value (the mode among them)."""
    return {
        "version": STATE_VERSION,
        "preset": config.name,
        "mode": config.perception.mode,
        "params": {t.key: t.value for t in tunables(config)},
    }


class StateFile:
    """Saves ``nav``'s config to ``path`` after each change; :meth:`restore` applies a saved one."""

    def __init__(self, path: Path):
        self.path = Path(path)

    def save(self, config: StackConfig) -> None:
        write_atomic(self.path, json.dumps(state_of(config), indent=1, default=list))

    def restore(self, nav: NavStack) -> bool:
        """Apply the saved params (and preset name) to ``nav``; keys this version no longer knows or
        refuses are skipped with a warning. False when there is no (readable) state file."""
        try:
            data = json.loads(self.path.read_text())
            params = dict(data["params"])
            preset = str(data["preset"])
        except FileNotFoundError:
            return False
        except (OSError, ValueError, KeyError, TypeError) as err:
            log.warning("state file %s unreadable (%s): starting from the preset", self.path, err)
            return False
        known = {t.key for t in tunables(nav.config)}
        for key in sorted(set(params) - known):
            log.warning("state file %s: %s is no longer a parameter, skipped", self.path, key)
            params.pop(key)
        for _ in range(3):
            try:
                config = apply_params(nav.config, params)
                break
            except ParamError as err:
                for key, msg in err.errors:
                    log.warning("state file %s: %s refused (%s), skipped", self.path, key, msg)
                    params.pop(key, None)
        else:
            return False
        nav.use_config(config.model_copy(update={"name": preset}))
        log.info("restored params and mode (%s) from %s", config.perception.mode, self.path)
        return True

    def attach(self, nav: NavStack, *, restore: bool = True) -> bool:
        """Restore (unless ``restore`` is False), then save after every change; returns whether restored."""
        restored = self.restore(nav) if restore else False
        nav.on_config_change(self.save)
        return restored
