"""Table III of the frequency benchmark: the paper's figures, the 2-core targets, and the text / markdown
reports of a result (``app.perf.frequencies``), plus the facts about the machine that measured it."""

from __future__ import annotations

import os
import platform
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

#: The paper's Table III (Jetson AGX Orin), Hz: (stage, mode) -> frequency.
PAPER_HZ = {
    ("perception", "lidar"): 20.0,
    ("perception", "mono"): 10.0,
    ("mapping", "lidar"): 16.0,
    ("mapping", "mono"): 6.0,
    ("local_planner", "lidar"): 12.0,
    ("local_planner", "mono"): 12.0,
}

#: A measured rate passes when it is at least this fraction of its target: a stage that keeps its rate
#: still measures a tick under it when the window's edges fall between its ticks, or after the one tick the
#: runner skips when a step overruns (the runner never bursts to catch up).
RATE_TOLERANCE = 0.95


@dataclass(frozen=True)
class Target:
    """A rate the live service must reach on the 2-core machine: in ``mode``, the output rate of ``stage``
    (``kind="stage"``) or of the sensor -> costmap chain from topic ``stage`` (``kind="chain"``)."""

    mode: Literal["lidar", "mono"]
    kind: Literal["stage", "chain"]
    stage: str
    min_hz: float
    label: str


TARGETS = (
    Target("lidar", "stage", "perception", 10.0, "LiDAR perception at the scan rate"),
    Target("lidar", "stage", "mapping", 10.0, "mapping"),
    Target("lidar", "stage", "local_planner", 12.0, "local planner (the paper's rate)"),
    Target("lidar", "stage", "global_planner", 2.0, "global planner"),
    Target("mono", "chain", "frame", 5.0, "mono end to end: camera frames reaching a costmap"),
)


def evaluate_targets(result: dict[str, Any], targets: tuple[Target, ...] = TARGETS) -> list[dict[str, Any]]:
    """Each target of a mode the result measured: the measured Hz and ``passed`` (None when the stage or
    chain is missing from the result, which is a failure to measure, not a pass)."""
    out = []
    by_mode = {m["mode"]: m for m in result.get("modes", [])}
    for target in targets:
        mode = by_mode.get(target.mode)
        if mode is None:
            continue
        if target.kind == "stage":
            entry = mode["stages"].get(target.stage)
        else:
            entry = mode["chain"] if mode["chain"]["topic"] == target.stage else None
        hz = None if entry is None else entry["hz"]
        out.append(
            {
                "mode": target.mode,
                "what": target.label,
                "key": f"{target.kind}:{target.stage}",
                "target_hz": target.min_hz,
                "hz": hz,
                "passed": None if hz is None else hz >= RATE_TOLERANCE * target.min_hz,
            }
        )
    return out


def machine_facts() -> dict[str, Any]:
    """CPU model, logical cores (all and usable by this process), load average, OS and Python."""
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    load = [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None
    return {
        "cpu": model,
        "cores": os.cpu_count(),
        "usable_cores": usable,
        "loadavg_at_start": load,
        "os": platform.platform(),
        "python": platform.python_version(),
    }


def git_commit(root: Path) -> str | None:
    """The checkout's commit (``+dirty`` with uncommitted changes to tracked files), None outside git."""
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    return head + ("+dirty" if dirty else "")


def _f(v: float | None, d: int = 1) -> str:
    return "-" if v is None else f"{v:.{d}f}"


def _verdict(passed: bool | None) -> str:
    return {True: "pass", False: "FAIL", None: "not measured"}[passed]


def _what(mode: dict[str, Any], quote: str = "") -> str:
    """The preset (and for mono the depth model) a mode ran with."""
    out = f"preset {quote}{mode['preset']}{quote}"
    if mode["depth_model"] is not None:
        out += f", depth model {quote}{mode['depth_model']}{quote}"
    return out


def _chain_line(c: dict[str, Any]) -> str:
    return (
        f"{c['topic']} -> costmap: {_f(c['hz'], 2)} Hz ({c['costmaps']} costmaps; {c['topic']} published at "
        f"{_f(c['sensor_hz'], 2)} Hz, {_f(None if c['reached'] is None else 100 * c['reached'])} % reached "
        f"a costmap), latency median {_f(c['latency_ms_median'])} ms, p95 {_f(c['latency_ms_p95'])} ms"
    )


def _depth_line(d: dict[str, Any]) -> str:
    if "skipped" in d:
        return f"Depth Anything V2-S on ONNX Runtime: not measured ({d['skipped']})"
    return (
        f"Depth Anything V2-S on ONNX Runtime {d['onnxruntime']} ({d['providers']}), input {d['input']} "
        f"from a {d['image']} frame, weights: {d['weights']}: median {_f(d['ms_median'])} ms, p95 "
        f"{_f(d['ms_p95'])} ms over {d['frames']} frames -> {_f(d['hz'], 2)} Hz"
    )


def format_text(result: dict[str, Any]) -> str:
    """The plain-text report: one table per mode, its chain, the depth network, the targets."""
    m0 = result["machine"]
    lines = [
        f"Stage output frequencies of the live service ({result['service']}), world {result['world']} "
        f"(goal {result['goal']}), commit {result['commit']}",
        f"machine: {m0['cpu']}, {m0['usable_cores']} of {m0['cores']} cores, load {m0['loadavg_at_start']}",
    ]
    for m in result["modes"]:
        lines.append(
            f"\n{m['mode']} ({_what(m)}), {m['seconds']} s measured after {m['settle_s']} s, "
            f"goal {m['goal_state']}, robot at {m['robot_xy']}, goals ended {_ended(m)}"
        )
        lines.append(
            f"  {'stage':15s} {'Hz':>7s} {'config':>7s} {'paper':>6s} {'step ms':>8s} {'p95':>7s} "
            f"{'cpu ms':>7s} {'max Hz':>7s}"
        )
        for name, s in m["stages"].items():
            lines.append(
                f"  {name:15s} {_f(s['hz']):>7s} {_f(s['configured_hz']):>7s} {_f(s['paper_hz']):>6s} "
                f"{_f(s['step_ms_median']):>8s} {_f(s['step_ms_p95']):>7s} {_f(s['cpu_ms_median']):>7s} "
                f"{_f(s['max_hz_from_step']):>7s}"
                + (f"  errors {s['errors']}" if s["errors"] else "")
                + (f"  {s['timing']}" if s["timing"] != "ok" else "")
            )
        lines.append("  " + _chain_line(m["chain"]))
    lines.append("\n" + _depth_line(result["depth_network"]))
    tolerance = 100 * (1 - RATE_TOLERANCE)
    lines.append(f"\ntargets (2 cores; a rate within {tolerance:.0f} % of its target passes):")
    for t in result["targets"]:
        lines.append(
            f"  {t['mode']:5s} {t['what']:52s} >= {t['target_hz']:4.1f} Hz: {_f(t['hz'], 2):>6s}  "
            f"{_verdict(t['passed'])}"
        )
    return "\n".join(lines)


def format_markdown(result: dict[str, Any]) -> str:
    """A ``README.md`` for ``docs/results/frequencies/``: command, commit, machine, Table III per mode, the
    chain, the depth network and the targets, with what each column means."""
    m0 = result["machine"]
    out = [
        "# Stage frequencies of the live service (Table III)",
        "",
        f"- command: `{result['command']}`",
        f"- commit: `{result['commit']}`; measured {result['date']}",
        f"- machine: {m0['cpu']}, {m0['usable_cores']} usable of {m0['cores']} logical cores, load average "
        f"{m0['loadavg_at_start']} at start; {m0['os']}, Python {m0['python']}",
        f"- service: {result['service']}",
        f"- world `{result['world']}`, the robot driving to goal `{result['goal']}` and back to the start "
        "while measuring (a goal that ends is followed by the next at once, so the planners are measured "
        "while navigating)",
        "",
        "Hz: outputs per second over the window; config: the stage's configured tick rate; paper: Table III "
        "on the Jetson AGX Orin; step ms / p95: wall time of the steps that produced an output (median, "
        "95th percentile); cpu ms: that step's CPU time on its thread (the rest of the wall time is waiting "
        "for a core or the GIL); max Hz: 1 / median step time; timing: the watchdog's verdict at the end "
        "(`slow`: steps longer than the slow factor times the period, `stalled`: a step that has not "
        "returned within the stall time).",
    ]
    for m in result["modes"]:
        out += [
            "",
            f"## {m['mode']} ({_what(m, '`')})",
            "",
            f"{m['seconds']} s measured after {m['settle_s']} s of driving; goal {m['goal_state']}, robot at "
            f"{m['robot_xy']}; goals ended during the run: {_ended(m)}.",
            "",
            "| stage | Hz | config Hz | paper Hz | step ms | p95 ms | cpu ms | max Hz | timing |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---|",
        ]
        for name, s in m["stages"].items():
            out.append(
                f"| {name} | {_f(s['hz'])} | {_f(s['configured_hz'])} | {_f(s['paper_hz'])} | "
                f"{_f(s['step_ms_median'])} | {_f(s['step_ms_p95'])} | {_f(s['cpu_ms_median'])} | "
                f"{_f(s['max_hz_from_step'])} | {s['timing']} |"
            )
        out += ["", f"End to end: {_chain_line(m['chain'])}."]
        if m.get("replan_hz") is not None:
            out.append(
                f"The global planner ticks at its configured rate and replans at {m['replan_hz']:g} Hz "
                "(`planning.astar.replan_rate_hz`), or at once when a costmap blocks its path."
            )
    out += [
        "",
        "## Depth Anything V2-S on ONNX Runtime",
        "",
        _depth_line(result["depth_network"]) + ".",
        "",
        "## Targets (2 cores)",
        "",
        f"A rate within {100 * (1 - RATE_TOLERANCE):.0f} % of its target passes. End to end (mono): the "
        "number of distinct camera frames whose costmap was published, per second.",
        "",
        "| mode | what | target Hz | measured Hz | |",
        "|---|---|---:|---:|---|",
    ]
    for t in result["targets"]:
        out.append(
            f"| {t['mode']} | {t['what']} | {t['target_hz']:g} | {_f(t['hz'], 2)} | {_verdict(t['passed'])} |"
        )
    return "\n".join(out) + "\n"


def _ended(m: dict) -> str:
    """The goals that ended during a mode's run, by state (``none`` when the first was still active)."""
    ended = m.get("goals") or {}
    return ", ".join(f"{n} {state}" for state, n in sorted(ended.items())) or "none"
