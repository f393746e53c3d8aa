"""Why a run failed, in terms a user can act on, derived from what its episode record holds
(:class:`~stack.bench.results.EpisodeResult`, the signals of :mod:`stack.bench.signals`).

The causes, checked in this order (the first that fits names the run):

- ``collision``: the robot touched an obstacle;
- ``ground_filter_unsuited``: the map was lethal under or around the robot's own footprint at the start,
  under the footprint later, or over most of the local map, or (LiDAR runs, from the map-quality observer's
  ground truth) a good share of its lethal cells had no obstacle of the world near them (the ground filter
  marks ground as obstacle: the terrain is not what the preset's cloth was made for; a camera's false
  lethal cells are mostly depth error, not the ground filter's);
- ``no_path_at_clearance``: the global planner had no path for a good share of the run (no passage wide
  enough for the footprint at the clearance the costmap asks);
- ``oscillating``: most failed local-planner cycles were oscillations;
- ``boxed_in``: the run ended with the robot standing, most failed cycles finding no feasible trajectory
  (the footprint cannot turn or drive out of the spot);
- ``timeout_stuck`` / ``timeout_moving``: the timeout came with the robot standing for the last
  :data:`STUCK_S` s or more or for most of the run (inching between stops), or while it was driving;
- ``other``: none of these (the record's own reason stands).

A record written before the signals existed has them None: those checks are skipped (the standing time
is then taken from the recorded trajectory).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from stack.bench.protocol import Protocol
from stack.bench.results import EpisodeResult
from stack.bench.signals import stationary_times

Cause = Literal[
    "",
    "collision",
    "ground_filter_unsuited",
    "no_path_at_clearance",
    "oscillating",
    "boxed_in",
    "timeout_stuck",
    "timeout_moving",
    "other",
]

#: Lethal fraction of the footprint on the first local map from which the ground filter is blamed.
START_FOOTPRINT_LETHAL = 0.2
#: Lethal fraction of the known cells around the robot (circumscribed disc + 1 m) on the first map.
START_SURROUND_LETHAL = 0.5
#: Lethal fraction of the footprint at any time of the run (no collision: the robot stands on it).
FOOTPRINT_LETHAL = 0.5
#: Median lethal fraction of the local map's known cells (a dense forest driven well stays near 0.35).
LOCAL_MAP_LETHAL = 0.7
#: Share of the local map's lethal cells with no world obstacle near them (map-quality observer, LiDAR runs;
#: the paper worlds' LiDAR rows stay below 0.1).
MAP_FALSE_LETHAL = 0.2
#: Share of the run's time without a global path.
NO_PATH_SHARE = 0.25
#: Share of the failed local-planner cycles with one reason that makes it the run's.
FAILURE_SHARE = 0.5
#: Fewest failed cycles with a reason that make it the run's (about a second of the planner's cycles; a
#: handful in a long run is noise).
MIN_FAILED_CYCLES = 12
#: s standing at the end of the run that make it stuck.
STUCK_S = 10.0
#: s standing at the end of an abort that make it boxed in.
BOXED_S = 3.0
#: Share of the run's time standing (however it was broken up) that makes it stuck.
STANDING_SHARE = 0.5

#: What to try, per cause.
ADVICE: dict[Cause, str] = {
    "": "",
    "collision": "the footprint touched an obstacle: check the obstacle's height against the costmap "
    "threshold (mapping.costmap.thresholds) and the planners' clearances",
    "ground_filter_unsuited": "the ground filter marks the ground as obstacle on this terrain: soften the "
    "cloth (ground.csf.rigidness, ground.csf.time_step) or turn on ground.csf.slope_smooth",
    "no_path_at_clearance": "no passage wide enough for the footprint at the clearance asked: check the "
    "narrowest gap on the route against the robot's width plus planning.astar.min_clearance and the "
    "costmap's inflation",
    "oscillating": "the local planner alternated between turning directions without progress: raise "
    "planning.teb.selection_cost_hysteresis or enable planning.local.manoeuvre",
    "boxed_in": "the footprint could neither turn forward nor drive out of the spot: enable the "
    "manoeuvres (planning.local.manoeuvre.enabled) for rotation in place and short reversing",
    "timeout_stuck": "the robot stood still until the timeout: see the failed cycles' reasons",
    "timeout_moving": "still driving at the timeout: the driven route was much longer than the reference "
    "(detours, slow speed); check the path length against the reference",
    "other": "",
}


@dataclass(frozen=True)
class Diagnosis:
    """A run's cause, the numbers behind it (``detail``) and what to try (``advice``)."""

    cause: Cause
    detail: str = ""

    @property
    def advice(self) -> str:
        return ADVICE[self.cause]


def _dominant(r: EpisodeResult, reasons: tuple[str, ...]) -> tuple[bool, int]:
    """Whether ``reasons`` make up at least :data:`FAILURE_SHARE` of the run's failed cycles and
    :data:`MIN_FAILED_CYCLES` or more of them, and their count."""
    total = sum(r.local_failures.values())
    n = sum(r.local_failures.get(k, 0) for k in reasons)
    return n >= MIN_FAILED_CYCLES and n >= FAILURE_SHARE * total, n


def _ground(r: EpisodeResult) -> str:
    """The detail when the ground filter is to blame, else ""."""
    checks = (
        (r.start_footprint_lethal, START_FOOTPRINT_LETHAL, "of the footprint lethal at the start"),
        (r.start_surround_lethal, START_SURROUND_LETHAL, "of the cells around the robot lethal at the start"),
        (r.footprint_lethal_max, FOOTPRINT_LETHAL, "of the footprint lethal while driving"),
        (r.local_lethal_median, LOCAL_MAP_LETHAL, "of the local map lethal (median)"),
    )
    hits = [f"{v:.0%} {what}" for v, limit, what in checks if v is not None and v >= limit]
    false_lethal = (r.map_quality or {}).get("false_lethal_frac")
    if not r.config.startswith("mono") and false_lethal is not None and false_lethal >= MAP_FALSE_LETHAL:
        hits.append(f"{false_lethal:.0%} of the map's lethal cells on terrain with no obstacle near them")
    return "; ".join(hits)


def diagnose(r: EpisodeResult) -> Diagnosis:
    """The cause of ``r``'s failure (``""`` for a success), by the rules of the module docstring."""
    if r.success:
        return Diagnosis("")
    if r.outcome == "collision":
        return Diagnosis("collision", r.reason)
    ground = _ground(r)
    if ground:
        return Diagnosis("ground_filter_unsuited", ground)
    if r.no_path_s is not None and r.t_end > 0 and r.no_path_s >= NO_PATH_SHARE * r.t_end:
        return Diagnosis("no_path_at_clearance", f"no global path for {r.no_path_s:.0f} of {r.t_end:.0f} s")
    oscillating, n_osc = _dominant(r, ("oscillating",))
    if oscillating:
        return Diagnosis("oscillating", f"{n_osc} oscillating cycles")
    boxed, n_box = _dominant(r, ("no_feasible_trajectory", "goal_unreachable"))
    total, standing = r.stationary_s, r.stationary_end_s
    if total is None or standing is None:
        total, standing = stationary_times(r.trajectory, Protocol().stop_speed)
    mostly = r.t_end > 0 and total >= STANDING_SHARE * r.t_end
    if boxed and (standing >= (BOXED_S if r.outcome == "abort" else STUCK_S) or mostly):
        return Diagnosis(
            "boxed_in", f"{n_box} cycles without a feasible trajectory, standing the last {standing:.0f} s"
        )
    if r.outcome == "timeout":
        if standing >= STUCK_S or mostly:
            detail = f"standing {total:.0f} of {r.t_end:.0f} s, the last {standing:.0f} s"
            return Diagnosis("timeout_stuck", detail)
        driven = f"driven {r.path_length:.0f} m against a reference of {r.reference_length:.0f} m"
        return Diagnosis("timeout_moving", driven)
    return Diagnosis("other", r.reason)
