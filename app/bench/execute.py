"""Running a list of episodes, in this process, in ``jobs`` single-threaded worker processes, or as tasks
of a Ray cluster (:mod:`app.bench.cluster`).

Workers use the ``spawn`` start method and one thread each for every numerical library (OpenMP, MKL,
OpenBLAS, torch, the simulator's ray casting), so ``--jobs 2`` on a 2-core machine neither oversubscribes
nor changes any result. Results are returned in the order of ``specs`` whatever order they finish in.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from stack.bench import (
    EpisodeHooks,
    EpisodeResult,
    EpisodeSpec,
    OraclePath,
    Protocol,
    oracle_path,
    run_episode,
)
from stack.worlds import World, load_world

if TYPE_CHECKING:
    from app.bench.cluster import ClusterReport

log = logging.getLogger(__name__)

THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS")

_WORLDS: dict[str, World] = {}


def _world(name: str) -> World:
    if name not in _WORLDS:
        _WORLDS[name] = load_world(name)
    return _WORLDS[name]


def references(specs: Sequence[EpisodeSpec]) -> dict[tuple[str, str], OraclePath]:
    """The oracle path of every (world, goal) in ``specs`` (computed once, cached on disk)."""
    out: dict[tuple[str, str], OraclePath] = {}
    for s in specs:
        key = (s.world, s.goal)
        if key not in out:
            w = _world(s.world)
            if s.goal not in w.spec.goals:
                raise ValueError(f"world {s.world!r} has no goal {s.goal!r} (goals: {list(w.spec.goals)})")
            g = w.spec.goals[s.goal]
            out[key] = oracle_path(w, (g.x, g.y))
    return out


#: OpenBLAS entry points that set its thread count at run time (numpy's bundled build and plain builds).
_OPENBLAS_SETTERS = (
    "scipy_openblas_set_num_threads64_",
    "scipy_openblas_set_num_threads",
    "openblas_set_num_threads64_",
    "openblas_set_num_threads",
)


def limit_openblas_threads(n: int = 1) -> int:
    """Set the thread count of every OpenBLAS already loaded in this process (Linux; returns how many).

    The environment variables only act before numpy is imported; an in-process run (``--jobs 1``, tests)
    imports numpy first, and OpenBLAS's idle worker thread then spins after every small BLAS call (a 4 x 4
    transform, a least-squares fit): about a third of a mono episode's CPU time went there."""
    import ctypes

    try:
        with open("/proc/self/maps") as f:
            libs = {line.split()[-1] for line in f if "openblas" in line.lower() and ".so" in line}
    except OSError:
        return 0
    done = 0
    for path in sorted(libs):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in _OPENBLAS_SETTERS:
            setter = getattr(lib, name, None)
            if setter is not None:
                setter(int(n))
                done += 1
                break
    return done


def single_thread() -> None:
    """One thread for every numerical library of this process (what each ``--jobs`` worker runs with)."""
    for var in THREAD_VARS:
        os.environ[var] = "1"
    limit_openblas_threads(1)
    try:
        import torch

        torch.set_num_threads(1)
        torch.set_num_interop_threads(1)
    except (ImportError, RuntimeError):
        pass


def _init_worker(log_level: int) -> None:
    single_thread()
    logging.basicConfig(
        level=log_level, format="%(asctime)s %(levelname)s %(name)s[%(process)d]: %(message)s"
    )


def error_result(spec: EpisodeSpec, ref: OraclePath, exc: BaseException | str) -> EpisodeResult:
    """The record of a run that raised ``exc`` (or whose worker died: ``exc`` then says so)."""
    g = _world(spec.world).spec.goals[spec.goal]
    s = _world(spec.world).spec.start
    return EpisodeResult(
        config=spec.config,
        label=spec.label,
        world=spec.world,
        goal=spec.goal,
        run=spec.run,
        seed=spec.seed,
        goal_xy=(g.x, g.y),
        start=(s.x, s.y, s.yaw),
        outcome="error",
        success=False,
        reason=(exc if isinstance(exc, str) else f"{type(exc).__name__}: {exc}")[:300],
        obstacle_id=None,
        path_length=0.0,
        reference_length=round(ref.length, 4),
        final_xy=(s.x, s.y),
        final_distance=float("nan"),
        t_end=0.0,
        timeout_s=0.0,
        spl=0.0,
        spl_standard=0.0,
        dr=0.0,
        edge_mask=spec.edge_mask,
        smoothing=spec.smoothing,
    )


Task = tuple[int, EpisodeSpec, OraclePath, Protocol, EpisodeHooks | None]


def run_task(task: Task) -> tuple[int, EpisodeResult]:
    """Run one task; an exception becomes an ``error`` record (one broken run never stops the others)."""
    index, spec, ref, protocol, hooks = task
    try:
        world = _world(spec.world)
        return index, run_episode(spec, protocol=protocol, world=world, reference=ref, hooks=hooks)
    except Exception as exc:  # noqa: BLE001 - one broken run must not stop the benchmark
        log.error("run %s failed: %s\n%s", spec, exc, traceback.format_exc())
        return index, error_result(spec, ref, exc)


def _cost_estimate(spec: EpisodeSpec, ref: OraclePath) -> float:
    """Relative cost for scheduling (longest first keeps both workers busy to the end)."""
    return ref.length * (2.0 if spec.config.startswith("mono") else 1.0)


def run_specs(
    specs: Sequence[EpisodeSpec],
    *,
    protocol: Protocol | None = None,
    jobs: int = 1,
    on_result: Callable[[int, EpisodeResult], None] | None = None,
    partial_path: Path | None = None,
    hooks: EpisodeHooks | Sequence[EpisodeHooks | None] | None = None,
    ray: str | None = None,
    cluster: ClusterReport | None = None,
    on_spec_result: Callable[[int, EpisodeResult], None] | None = None,
) -> list[EpisodeResult]:
    """Run every spec; ``on_result(done_count, result)`` after each; ``partial_path`` receives the lines as
    they finish (in finishing order) so an interrupted benchmark keeps what it did. ``hooks`` (picklable for
    ``jobs > 1`` and Ray) go to every episode, or one per spec (a sweep's point parameters).

    ``ray``: run each episode as a task of a Ray cluster instead (``local``, ``auto`` or the head's
    address, :func:`app.bench.cluster.run_tasks_on_ray`); ``cluster`` then receives its nodes and retries.
    ``on_spec_result(index into specs, result)`` after each, before ``on_result``."""
    protocol = protocol or Protocol()
    refs = references(specs)
    per_spec = list(hooks) if isinstance(hooks, Sequence) else [hooks] * len(specs)
    if len(per_spec) != len(specs):
        raise ValueError(f"{len(per_spec)} hooks for {len(specs)} specs")
    tasks: list[Task] = [
        (k, s, refs[(s.world, s.goal)], protocol, h)
        for k, (s, h) in enumerate(zip(specs, per_spec, strict=True))
    ]
    order = sorted(tasks, key=lambda t: -_cost_estimate(t[1], t[2]))
    results: list[EpisodeResult | None] = [None] * len(tasks)
    partial = partial_path.open("w") if partial_path is not None else None

    def accept(done: int, index: int, result: EpisodeResult) -> None:
        results[index] = result
        if on_spec_result is not None:
            on_spec_result(index, result)
        if partial is not None:
            partial.write(result.to_json() + "\n")
            partial.flush()
        if on_result is not None:
            on_result(done, result)

    try:
        if ray is not None:
            from app.bench.cluster import run_tasks_on_ray

            run_tasks_on_ray(order, address=ray, cpus=jobs, accept=accept, report=cluster)
        elif jobs <= 1:
            single_thread()
            for done, task in enumerate(order, 1):
                accept(done, *run_task(task))
        else:
            saved = {v: os.environ.get(v) for v in THREAD_VARS}
            for v in THREAD_VARS:
                os.environ[v] = "1"  # inherited by the spawned workers before they import numpy
            try:
                ctx = mp.get_context("spawn")
                level = logging.getLogger().getEffectiveLevel()
                with ctx.Pool(jobs, initializer=_init_worker, initargs=(level,), maxtasksperchild=20) as pool:
                    for done, (index, result) in enumerate(pool.imap_unordered(run_task, order), 1):
                        accept(done, index, result)
            finally:
                for v, old in saved.items():
                    if old is None:
                        os.environ.pop(v, None)
                    else:
                        os.environ[v] = old
    finally:
        if partial is not None:
            partial.close()
    return [r for r in results if r is not None]
