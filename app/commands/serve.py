"""`offroad-nav serve`: the operator console (REST API + page + Viser 3D view) over the running stack."""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("serve", help="run the stack as a service with the operator console")
    p.add_argument("--world", default="easy", help="built-in world name or world file (default: easy)")
    p.add_argument("--mode", choices=["lidar", "mono"], default="lidar", help="perception path at start")
    p.add_argument(
        "--preset",
        default="all-terrain",
        help="parameter preset (all-terrain: one configuration for any terrain and either sensor; "
        "real-params | sim-tuned: the paper's released values)",
    )
    p.add_argument(
        "--host", default="127.0.0.1", help="interface to listen on (0.0.0.0 for the robot's WiFi)"
    )
    p.add_argument("--port", type=int, default=8000, help="REST API and page port")
    p.add_argument("--viser-port", type=int, default=8080, help="Viser 3D view port")
    p.add_argument("--no-viewer", action="store_true", help="do not start the Viser 3D view")
    p.add_argument("--seed", type=int, default=0, help="simulator seed")
    p.add_argument(
        "--depth-model",
        choices=["standin", "depth_anything_v2"],
        default=None,
        help="monocular depth network (default: the preset's perception.mono.depth_model)",
    )
    _access_arguments(p)
    _state_arguments(p)
    _source_arguments(p)
    p.add_argument("--switch-interval", type=float, default=0.001, help="Python GIL switch interval (s)")
    p.set_defaults(func=run)


def _access_arguments(p: argparse.ArgumentParser) -> None:
    """Who may reach the console and how: origins, read protection, TLS, body limit, the front process."""
    p.add_argument("--cors-origin", action="append", default=None, help="extra allowed origin (repeatable)")
    reads = p.add_mutually_exclusive_group()
    reads.add_argument(
        "--protect-reads",
        dest="protect_reads",
        action="store_true",
        default=None,
        help="reads and the stream need the token too (default whenever --host is beyond loopback)",
    )
    reads.add_argument(
        "--open-reads",
        dest="protect_reads",
        action="store_false",
        help="reads and the stream open without the token, even beyond loopback",
    )
    p.add_argument("--tls-cert", default=None, help="PEM certificate: serve the console over HTTPS")
    p.add_argument("--tls-key", default=None, help="PEM private key of --tls-cert")
    p.add_argument(
        "--max-body", type=int, default=1 << 20, help="largest request body in bytes (default 1 MiB)"
    )
    p.add_argument(
        "--in-process-api",
        action="store_true",
        help="serve /status and the costmap stream from the stack's own process (no front process)",
    )


def _state_arguments(p: argparse.ArgumentParser) -> None:
    """Where live state, user presets and loadable worlds live."""
    p.add_argument(
        "--state-file",
        type=Path,
        default=None,
        help="live params and mode are saved here on every change and restored at start (default: "
        "$OFFROAD_NAV_STATE, else $XDG_STATE_HOME/offroad-nav/state.json)",
    )
    p.add_argument("--fresh", action="store_true", help="ignore the state file at start (still save to it)")
    p.add_argument(
        "--presets-dir",
        type=Path,
        default=None,
        help="user presets folder (default: $XDG_CONFIG_HOME/offroad-nav/presets)",
    )
    p.add_argument(
        "--worlds-dir",
        type=Path,
        action="append",
        default=[],
        help="folder whose world files POST /sim/reset may load (repeatable; default: built-in worlds only)",
    )


def _source_arguments(p: argparse.ArgumentParser) -> None:
    """Where the data comes from (simulator, recording, live robot), recording, arming."""
    p.add_argument(
        "--source",
        default="sim",
        metavar="sim|replay:PATH|ros2",
        help="sim (default), replay:PATH (a ROS 1 / ROS 2 bag or MCAP played open loop) or ros2 (a live "
        "ROS 2 robot over DDS, closed loop; needs --robot)",
    )
    p.add_argument("--rate", type=float, default=1.0, help="replay speed (1 = the recording's rate)")
    p.add_argument("--loop", action="store_true", help="replay: start over at the end of the recording")
    p.add_argument("--robot", default=None, help="robot file (default settings/robots/sim.yaml)")
    p.add_argument("--record", type=Path, default=None, metavar="FILE.mcap", help="record the run as MCAP")
    p.add_argument(
        "--require-arm",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="the robot moves only once armed (safety.require_arm; default: the source decides, required "
        "for a live robot, not for sim / replay)",
    )


def _source(args: argparse.Namespace, config, world):
    """The config and world NavStack gets for ``--source`` (``UsageError`` on a bad one)."""
    from app.commands import UsageError
    from stack.core.robot_file import RobotFileError
    from stack.runtime.stages.replay_source import replay_config

    if args.source == "sim":
        return config, world
    if args.source == "ros2":
        from stack.runtime.stages.ros2_source import ros2_config

        if args.robot is None:
            raise UsageError("--source ros2 needs --robot settings/robots/NAME.yaml (topics, frames, DDS)")
        try:
            config = ros2_config(config, args.robot)
        except (RobotFileError, ValueError) as err:
            raise UsageError(f"--source ros2: {err}") from None
        return config, "ros2"
    kind, _, path = args.source.partition(":")
    if kind != "replay" or not path:
        raise UsageError(f"--source {args.source!r}: expected sim, replay:PATH or ros2")
    if not Path(path).exists():
        raise UsageError(f"--source {args.source}: no such recording")
    try:
        config = replay_config(config, path, rate=args.rate, loop=args.loop, robot=args.robot)
    except (RobotFileError, ValueError) as err:
        raise UsageError(f"--source {args.source}: {err}") from None
    return config, f"replay:{Path(path).name}"


def _recording(args: argparse.Namespace, nav):
    """A RecordingObserver on ``nav``'s runner for ``--record`` (None without it)."""
    if args.record is None:
        return None
    from stack.core.robot_file import SIM_ROBOT_FILE, load_robot_file
    from stack.recording.observer import RecordingObserver, mount_transforms

    robot = load_robot_file(args.robot or SIM_ROBOT_FILE)
    obs = RecordingObserver(args.record, static=mount_transforms(robot.extrinsics(), robot.base_frame))
    nav.runner.add_observer(obs)
    return obs


def _ros2_outputs(args: argparse.Namespace, nav):
    """The ROS 2 outputs (cmd_vel, costmaps, plans, goal, diagnostics) on ``nav``'s runner for ``--source
    ros2`` (None otherwise); started with the service."""
    if args.source != "ros2":
        return None
    from stack.core.robot_file import load_robot_file
    from stack.ros2.outputs import Ros2Outputs

    outputs = Ros2Outputs(
        load_robot_file(args.robot),
        stats=nav.runner.stats,
        goals=lambda x, y, frame: nav.set_goal(x, y, frame=frame),
        goal_gate=lambda: None if nav.drive_status()["armed"] else "goal_pose refused: robot not armed",
        runner_clock=nav.now,
    )
    nav.runner.add_observer(outputs)
    nav.add_status_section("ros2", lambda: {"outputs": outputs.info()})
    return outputs


def _check_tls(cert: str | None, key: str | None) -> None:
    """Refuse a missing, unreadable or unpaired TLS file before anything starts (a user's mistake)."""
    from app.commands import UsageError

    if (cert is None) != (key is None):
        raise UsageError("--tls-cert and --tls-key go together")
    for flag, path in (("--tls-cert", cert), ("--tls-key", key)):
        if path is not None and not Path(path).is_file():
            raise UsageError(f"{flag}: no such file: {path}")


def _settings(args: argparse.Namespace, presets_dir: Path) -> Any:
    """The service's settings from the command line."""
    from app.service import ServiceSettings
    from app.service.state import default_state_file

    return ServiceSettings(
        host=args.host,
        port=args.port,
        viser_port=args.viser_port,
        viewer=not args.no_viewer,
        front_process=not args.in_process_api,
        protect_reads=args.protect_reads,
        tls_cert=args.tls_cert,
        tls_key=args.tls_key,
        max_body_bytes=args.max_body,
        state_file=args.state_file or default_state_file(),
        restore_state=not args.fresh,
        presets_dir=presets_dir,
        worlds_dirs=args.worlds_dir,
        cors_origins=None
        if args.cors_origin is None
        else [*ServiceSettings(host=args.host, port=args.port).origins(), *args.cors_origin],
    )


def _announce(service: Any, settings: Any, nav: Any, world: str, seed: int) -> None:
    """Print where the console, the API and the 3D view are, the token and what runs."""
    print(f"console:  {service.url}/#token={settings.token}", flush=True)
    print(f"REST API: {service.url}/docs", flush=True)
    if service.viser_port is not None:
        where = (
            f"{service.url}/viewer/"
            if settings.front_process
            else f"http://127.0.0.1:{service.viser_port}"
        )
        print(f"3D view:  {where} (commands from the console's session only)", flush=True)
    print(f"token:    {settings.token}", flush=True)
    print(f"reads:    {'need the token' if settings.protect_reads else 'open'}", flush=True)
    drive = nav.drive_status()
    if drive["required"]:
        print(
            f"drive:    disarmed until armed (page: Arm, or POST /drive/arm); deadman "
            f"{drive['heartbeat_timeout_s']} s; STOP / Esc / POST /drive/stop stop and disarm",
            flush=True,
        )
    warning = settings.transport_warning()
    if warning:
        print(f"WARNING:  {warning}", flush=True)
    print(
        f"world {world}, mode {nav.mode}, preset {nav.config.name}, seed {seed}; "
        f"state {settings.state_file}; Ctrl-C stops",
        flush=True,
    )


@dataclass
class Console:
    """What ``serve`` runs: the stack, the service over it (API, front process, viewer as its settings say),
    its settings, the simulated world's name, and the optional recorder and ROS 2 outputs. Nothing is
    started yet."""

    nav: Any
    service: Any
    settings: Any
    world: str
    recording: Any = None
    outputs: Any = None


def build_console(args: argparse.Namespace) -> Console:
    """The console ``serve`` starts, built from its parsed arguments (``UsageError`` on bad ones). Also sets
    the process's GIL switch interval (``--switch-interval``), as ``serve`` does before anything starts; the
    frequency benchmark builds the live service through here too."""
    from app.service import Service
    from app.service.presets import default_presets_dir, resolve_preset
    from stack.config import apply_params, load_preset
    from stack.runtime import NavStack
    from stack.worlds import load_world

    _check_tls(args.tls_cert, args.tls_key)
    # Stage threads are CPU-bound Python: a short GIL switch interval keeps the API's event loop responsive.
    sys.setswitchinterval(args.switch_interval)
    world = load_world(args.world)
    presets_dir = args.presets_dir or default_presets_dir()
    config = load_preset(resolve_preset(args.preset, presets_dir), world=world.name, mode=args.mode)
    if args.depth_model is not None:
        config = apply_params(config, {"perception.mono.depth_model": args.depth_model})
    settings = _settings(args, presets_dir)
    config, world_ref = _source(args, config, world)
    if args.require_arm is not None:  # fixed for a run: set here, never through apply_params
        safety = config.safety.model_copy(update={"require_arm": args.require_arm})
        config = config.model_copy(update={"safety": safety})
    nav = NavStack(config, world=world_ref, seed=args.seed)
    recording = _recording(args, nav)
    outputs = _ros2_outputs(args, nav)
    return Console(nav, Service(nav, settings), settings, world.name, recording, outputs)


def run(args: argparse.Namespace) -> int:
    console = build_console(args)
    nav, service, settings = console.nav, console.service, console.settings
    recording, outputs = console.recording, console.outputs
    stop = threading.Event()

    def _on_signal(signum, frame) -> None:  # noqa: ARG001
        log.info("signal %d: shutting down", signum)
        stop.set()

    previous = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        service.start()
        if outputs is not None:
            outputs.start()
        _announce(service, settings, nav, console.world, args.seed)
        while not stop.wait(0.5):
            pass
    finally:
        if outputs is not None:
            outputs.close()  # its last word is a zero cmd_vel
        service.stop()
        if recording is not None:
            recording.close()
            print(f"recorded {args.record}", flush=True)
        for s, h in previous.items():
            signal.signal(s, h)
    alive = [t.name for t in threading.enumerate() if t.name.startswith("stage-")]
    print(
        "stopped" + (f" (threads still alive: {alive})" if alive else ": all stage threads joined"),
        flush=True,
    )
    return 0
