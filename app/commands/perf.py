"""`offroad-nav perf NAME [--json]`: benchmarks, discovered from the modules of ``app.perf``.

Each module of ``app.perf`` exposes ``add_arguments(parser)``, ``run(args) -> dict`` (the JSON result) and
``format_text(result) -> str`` (the plain-text report).
"""

from __future__ import annotations

import argparse
import importlib
import json
import pkgutil

import app.perf


def _handler(module_name: str):
    def run(args: argparse.Namespace) -> int:
        module = importlib.import_module(module_name)
        result = module.run(args)
        if args.json:
            print(json.dumps(result, default=float))
        else:
            print(module.format_text(result))
        return 0

    return run


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("perf", help="benchmarks (medians, ratios against references)")
    perf_sub = parser.add_subparsers(dest="perf_name", required=True)
    for info in sorted(pkgutil.iter_modules(app.perf.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module_name = f"app.perf.{info.name}"
        module = importlib.import_module(module_name)
        p = perf_sub.add_parser(info.name, help=(module.__doc__ or "").strip().splitlines()[0])
        p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
        module.add_arguments(p)
        p.set_defaults(func=_handler(module_name))
