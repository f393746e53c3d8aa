"""`offroad-nav replay BAG --ekf CONFIG.yaml --out track.csv [--plot track.png]`: fuse a recording;
`offroad-nav replay BAG --stack --out DIR [--robot FILE]`: the whole pipeline over it, offline."""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from app.commands import UsageError
from stack.localization import FilterState, NavSatTransform, load_ekf_config
from stack.localization.measurements import GnssFix
from stack.replay import replay_through_ekf


def write_track_csv(path: Path, track: list[FilterState]) -> None:
    """One row per filter tick: t and the 15 states (robot_localization order)."""
    names = [
        "x",
        "y",
        "z",
        "roll",
        "pitch",
        "yaw",
        "vx",
        "vy",
        "vz",
        "vroll",
        "vpitch",
        "vyaw",
        "ax",
        "ay",
        "az",
    ]
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t", *names])
        for s in track:
            w.writerow([f"{s.t:.6f}", *(f"{v:.6f}" for v in s.x)])


def fixes_enu(fixes: list[GnssFix], navsat: NavSatTransform | None = None) -> np.ndarray:
    """(N, 3) ENU of the fixes at the navsat datum (or at the first fix)."""
    if navsat is None or not navsat.initialized:
        from stack.localization import LocalTangentPlane

        f0 = fixes[0]
        plane = LocalTangentPlane(f0.latitude, f0.longitude, f0.altitude)
    else:
        plane = navsat.plane
    return np.array([plane.to_enu(f.latitude, f.longitude, f.altitude) for f in fixes])


def plot_tracks(
    path: Path,
    fixes: np.ndarray,
    tracks: dict[str, np.ndarray],
    *,
    title: str,
    note: str = "",
    fixes_label: str = "GPS fixes",
) -> None:
    """Top view (ENU metres) of GNSS fixes and fused tracks, saved as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 8))
    if len(fixes):
        ax.plot(fixes[:, 0], fixes[:, 1], ".", ms=2.5, color="0.55", label=fixes_label)
        ax.plot(fixes[-1, 0], fixes[-1, 1], "kx", ms=9, label=f"last of {fixes_label}")
    for (name, xy), color in zip(tracks.items(), ["tab:blue", "tab:red", "tab:green"], strict=False):
        ax.plot(xy[:, 0], xy[:, 1], "-", lw=1.6, color=color, label=name)
        ax.plot(xy[-1, 0], xy[-1, 1], "o", color=color)
    ax.plot(0, 0, "k^", label="start / datum")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title(title, fontsize=10)
    if note:
        ax.text(0.01, 0.01, note, transform=ax.transAxes, fontsize=8, va="bottom")
    ax.legend(loc="best", fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def _load_ekf(path: str):
    """The EKF config, or ``UsageError`` naming the file and the first bad field."""
    from pydantic import ValidationError

    try:
        return load_ekf_config(path)
    except ValidationError as err:
        e = err.errors()[0]
        field = ".".join(str(p) for p in e["loc"]) or "(root)"
        raise UsageError(f"{path}: {field}: {e['msg']} ({err.error_count()} errors)") from None
    except AttributeError:  # a YAML file that is not a mapping
        raise UsageError(f"{path}: an EKF config is a mapping of its fields") from None


def _check_recording(bag: str, topics: set[str]) -> None:
    """``UsageError`` when ``bag`` is missing, not a recording, or holds none of ``topics``."""
    from rosbags.highlevel import AnyReaderError

    from stack.replay import BagReplay

    if not Path(bag).exists():
        raise UsageError(f"{bag}: no such recording")
    try:
        types = BagReplay(bag).topic_types()
    except AnyReaderError as err:
        raise UsageError(f"{bag}: not a readable ROS 1 / ROS 2 bag or MCAP ({err})") from None
    if topics and not topics & set(types):
        raise UsageError(
            f"{bag}: none of the EKF config's topics {sorted(topics)} is recorded (it has {sorted(types)})"
        )


def _handler(args: argparse.Namespace) -> int:
    if args.stack:
        from app.stack_replay import stack_command

        return stack_command(args, check_recording=_check_recording)
    if args.ekf is None:
        raise UsageError("--ekf CONFIG.yaml is required (or --stack for the whole pipeline)")
    cfg = _load_ekf(args.ekf)
    _check_recording(args.bag, {s.topic for s in cfg.sensors.values() if s.topic})
    run = replay_through_ekf(args.bag, cfg)
    if not run.track:
        print("no messages of the configured topics in the recording")
        return 1
    write_track_csv(Path(args.out), run.track)
    final = run.track[-1]
    p = final.pose
    print(
        f"final pose ({cfg.world_frame}) t={final.t:.3f}: x={p.x:.3f} y={p.y:.3f} z={p.z:.3f} "
        f"roll={p.roll:.3f} pitch={p.pitch:.3f} yaw={p.yaw:.3f}"
    )
    print(json.dumps(run.ekf.report(), default=float))
    if args.plot:
        X = np.array([s.x[:3] for s in run.track])
        navsat = run.ekf.navsat if run.ekf.navsat.initialized else None
        enu = fixes_enu(run.fixes, navsat) if run.fixes else np.zeros((0, 3))
        xy = navsat.world_to_enu(X)[:, :2] if navsat is not None else X[:, :2]
        plot_tracks(
            Path(args.plot), enu, {"EKF": xy}, title=f"{Path(args.bag).name} through {Path(args.ekf).name}"
        )
        print(f"wrote {args.plot}")
    print(f"wrote {args.out} ({len(run.track)} rows)")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "replay", help="replay a ROS 1/2 bag or MCAP through the EKF and write the fused track"
    )
    p.add_argument("bag", help="ROS 1 .bag, ROS 2 bag folder or .mcap")
    p.add_argument("--ekf", default=None, help="EKF config YAML (settings/localization/*.yaml)")
    p.add_argument("--out", required=True, help="CSV of the fused track (--stack: output folder)")
    p.add_argument("--stack", action="store_true", help="the whole pipeline (perception .. command gate)")
    p.add_argument("--robot", default=None, help="--stack: robot file (default settings/robots/sim.yaml)")
    p.add_argument(
        "--preset", default="all-terrain", help="--stack: parameter preset (default all-terrain)"
    )
    p.add_argument("--mode", choices=["lidar", "mono"], default="lidar", help="--stack: perception path")
    p.add_argument("--goal", default=None, metavar="X,Y", help="--stack: a goal (odom, m) to plan towards")
    p.add_argument("--t-max", type=float, default=3600.0, help="--stack: stop after this many seconds")
    p.add_argument("--seed", type=int, default=0, help="--stack: the simulated depth stand-in's seed")
    p.add_argument("--plot", default=None, help="PNG top view of the track over the GPS fixes")
    p.set_defaults(func=_handler)
