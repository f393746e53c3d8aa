"""Which worlds ``POST /sim/reset`` may load: the built-in ones and world files under the configured
folders (``ServiceSettings.worlds_dirs``), never any other path on the server."""

from __future__ import annotations

import logging
import os
import stat
from collections.abc import Sequence
from pathlib import Path

from stack.worlds import WorldFileError, list_worlds, load_world

log = logging.getLogger(__name__)

#: A world file larger than this is refused unread (the built-in ones are a few kB).
MAX_WORLD_FILE_BYTES = 1 << 20
WORLD_SUFFIXES = (".yaml", ".yml")


class WorldRefused(ValueError):
    """A world the service will not load; the message names the world and never quotes the file."""

    def __init__(self, world: str, reason: str):
        self.world = world
        super().__init__(f"world {world!r}: {reason}")


def _inside(path: Path, folders: Sequence[Path]) -> bool:
    return any(path.is_relative_to(Path(os.path.realpath(f))) for f in folders)


def resolve_reset_world(world: str, folders: Sequence[Path]) -> str:
    """The built-in name, or the real path of a world file under one of ``folders`` (a relative name is
    looked up in each folder), checked to be a regular ``.yaml`` file of at most
    :data:`MAX_WORLD_FILE_BYTES` that loads as a world. ``WorldRefused`` otherwise."""
    if world in list_worlds():
        return world
    if not folders:
        raise WorldRefused(
            world, f"not a built-in world ({', '.join(list_worlds())}); no worlds folder is set"
        )
    given = Path(world)
    candidates = [given] if given.is_absolute() else [Path(f) / given for f in folders]
    for candidate in candidates:
        real = Path(os.path.realpath(candidate))  # follows links and "..": the real place decides
        if not _inside(real, folders):
            continue
        try:
            st = real.stat()
        except OSError:
            continue
        if not stat.S_ISREG(st.st_mode):
            raise WorldRefused(world, "not a regular file")
        if real.suffix not in WORLD_SUFFIXES:
            raise WorldRefused(world, f"a world file ends in {' or '.join(WORLD_SUFFIXES)}")
        if st.st_size > MAX_WORLD_FILE_BYTES:
            raise WorldRefused(world, f"larger than {MAX_WORLD_FILE_BYTES} bytes")
        try:
            load_world(real)
        except (WorldFileError, OSError, UnicodeDecodeError) as err:
            log.warning("reset to %s refused: %s", real, err)
            raise WorldRefused(world, "not a valid world file (details in the service log)") from None
        return str(real)
    raise WorldRefused(world, "not a built-in world nor a world file under the worlds folders")
