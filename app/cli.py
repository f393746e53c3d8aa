"""`offroad-nav` command line: subcommands are discovered from the modules of ``app.commands``.

Each module there exposes ``register(subparsers) -> None`` and attaches its handler with
``parser.set_defaults(func=handler)``; a handler takes the parsed ``argparse.Namespace`` and returns an
exit code. A user's mistake (a missing or unreadable file, an unknown world, preset or name, a bad value:
``UsageError``, ``OSError``, ``WorldFileError``, ``ParamError``...) is one line on stderr and exit code 2;
``--log-level DEBUG`` adds the traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import pkgutil
import sys
import typing

import yaml

import app.commands
from app.commands import UsageError

log = logging.getLogger(__name__)


class _Parser(argparse.ArgumentParser):
    """Argument errors as one line naming the command (argparse's own adds the usage block)."""

    def error(self, message: str) -> typing.NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _user_errors() -> tuple[type[BaseException], ...]:
    """What a handler raises for bad input rather than a bug: reported in one line with exit code 2."""
    from stack.config import ParamError
    from stack.core.robot_file import RobotFileError
    from stack.runtime import GoalRejected
    from stack.worlds import WorldFileError

    return (UsageError, OSError, WorldFileError, ParamError, GoalRejected, yaml.YAMLError, RobotFileError)


def build_parser() -> argparse.ArgumentParser:
    """The full parser with every registered subcommand."""
    parser = _Parser(prog="offroad-nav", description=__doc__.splitlines()[0])
    parser.add_argument("--log-level", default="INFO", choices=["DEBUG", "INFO", "WARNING", "ERROR"])
    sub = parser.add_subparsers(dest="command", required=True)
    for info in sorted(pkgutil.iter_modules(app.commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"app.commands.{info.name}")
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``offroad-nav`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=args.log_level, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        return 130
    except _user_errors() as err:
        log.debug("%s failed", args.command, exc_info=True)  # --log-level DEBUG shows the traceback
        text = " ".join(str(err).split()) or type(err).__name__
        print(f"offroad-nav {args.command}: error: {text}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
