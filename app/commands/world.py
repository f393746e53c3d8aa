"""`offroad-nav world list | show | generate`: the built-in worlds, a top view of any world file, procedural
worlds."""

from __future__ import annotations

import argparse
import sys

from stack.worlds import WorldFileError, list_worlds, load_world


def _summary(counts: dict[str, int]) -> str:
    parts = []
    for kind in ("cube", "box", "tree", "rock", "wall"):
        n = counts.get(kind, 0)
        if not n:
            continue
        if kind == "tree":
            parts.append(f"{n} trees ({counts.get('trees_with_trunk', 0)} with trunk collider)")
        else:
            parts.append(f"{n} {kind}{'s' if n > 1 else ''}")
    if counts.get("grass"):
        parts.append(f"{counts['grass']} grass patch{'es' if counts['grass'] > 1 else ''}")
    return ", ".join(parts) or "no obstacles"


def _list(args: argparse.Namespace) -> int:
    for name in list_worlds():
        try:
            w = load_world(name)
        except WorldFileError as err:
            print(f"{name}: INVALID: {err}", file=sys.stderr)
            continue
        terrain = w.spec.terrain.kind
        if w.heights is not None:
            ny, nx = w.heights.shape
            terrain += f" {nx}x{ny}, {w.heights.min():+.2f}..{w.heights.max():+.2f} m"
        print(f"{name:8s} {w.spec.description}")
        print(
            f"{'':8s}   terrain: {terrain}; {_summary(w.counts())}; goals: {', '.join(w.spec.goals) or '-'}"
        )
    return 0


def _show(args: argparse.Namespace) -> int:
    from app.plots import save_world_png  # matplotlib only when drawing

    try:
        world = load_world(args.world)
    except WorldFileError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    only = [g.strip() for g in args.only.split(",") if g.strip()] if args.only else None
    if only:
        unknown = sorted(set(only) - set(world.spec.goals))
        if unknown:
            print(f"error: unknown goals {unknown}; the world has {list(world.spec.goals)}", file=sys.stderr)
            return 2
    out = save_world_png(
        world,
        args.out,
        goals=args.goals,
        reference_paths=args.reference_paths,
        only_goals=only,
        title=args.title,
        dpi=args.dpi,
    )
    print(f"wrote {out}")
    return 0


def _generate(args: argparse.Namespace) -> int:
    from stack.worlds.generate import generate, write_world

    params: dict[str, float] = {}
    for item in args.param:
        key, sep, value = item.partition("=")
        try:
            params[key.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep or not key.strip():
            print(f"error: --param {item!r}: expected NAME=NUMBER", file=sys.stderr)
            return 2
    try:
        g = generate(args.family, args.seed, params)
    except ValueError as err:  # a parameter out of range, or no feasible world with these parameters
        print(f"error: {err}", file=sys.stderr)
        return 2
    out = write_world(g.spec, g.heights, args.out)
    info = g.spec.generator
    replaced = f" (seed {args.seed} was infeasible; {g.attempts} tried)" if info.attempt else ""
    print(f"wrote {out}: {args.family} world from seed {info.seed}{replaced}; {_summary(g.world().counts())}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("world", help="list the built-in worlds, draw a world's top view")
    world_sub = parser.add_subparsers(dest="world_command", required=True)

    p_list = world_sub.add_parser("list", help="built-in worlds: description and obstacle counts")
    p_list.set_defaults(func=_list)

    p_show = world_sub.add_parser("show", help="top-view PNG of a world (like the paper's Fig. 4)")
    p_show.add_argument(
        "world", metavar="NAME_OR_PATH", help=f"built-in name ({', '.join(list_worlds())}) or a file"
    )
    p_show.add_argument("--out", required=True, metavar="FILE.png", help="PNG to write")
    p_show.add_argument(
        "--goals", action=argparse.BooleanOptionalAction, default=True, help="draw goals and reference paths"
    )
    p_show.add_argument(
        "--reference-paths",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="draw the reference paths",
    )
    p_show.add_argument("--only", metavar="GOAL[,GOAL]", help="restrict goals and paths to these names")
    p_show.add_argument("--title", help="figure title (default: the world's name)")
    p_show.add_argument("--dpi", type=int, default=150, help="resolution of the PNG (default 150)")
    p_show.set_defaults(func=_show)

    from stack.worlds.generate import FAMILIES

    p_gen = world_sub.add_parser(
        "generate", help="a procedural world, checked feasible for the robot (see settings/worlds)"
    )
    p_gen.add_argument("--family", required=True, choices=FAMILIES, help="layout family")
    p_gen.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p_gen.add_argument("--out", required=True, metavar="FILE.yaml", help="world file (heights: .npy beside)")
    p_gen.add_argument(
        "--param", action="append", default=[], metavar="NAME=VALUE", help="fix a family parameter (repeats)"
    )
    p_gen.set_defaults(func=_generate)
