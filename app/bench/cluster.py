"""Episodes as tasks of a Ray cluster (``bench --ray`` / ``sweep --ray``).

``local`` starts a Ray on this machine for the run; ``auto`` joins the cluster this machine belongs to and
any other text is the head's address (Ray's own ``address`` semantics). Each task runs one episode with the
settings of a ``--jobs`` worker (one thread per numerical library, set in the worker's environment before
numpy loads and again in the task), so on one machine the records are those of the process pool, bit for
bit. Results come back in completion order. A task whose worker dies (killed, out of memory, node lost) is
submitted once more and the retry is reported; a second death gives an ``error`` record. Each task says
which node ran it and that node's CPU model, since vectorised code paths, and so the last bits of a run, may
differ between CPU models.
"""

from __future__ import annotations

import logging
import os
import platform
import socket
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from app.bench.execute import THREAD_VARS, Task, error_result, run_task, single_thread
from stack.bench import EpisodeResult

log = logging.getLogger(__name__)


@dataclass
class NodeUse:
    """One node of the cluster as the run saw it."""

    host: str
    cpu: str
    episodes: int = 0


@dataclass
class ClusterReport:
    """Where a Ray run went: the nodes (by Ray node id) and the tasks retried after their worker died."""

    address: str = ""
    nodes: dict[str, NodeUse] = field(default_factory=dict)
    retried: list[str] = field(default_factory=list)

    def notes(self) -> list[str]:
        """Report lines: the address, every node's host, CPU model and episodes, and the retries."""
        nodes = "; ".join(
            f"{n.host} ({n.cpu}): {n.episodes} episode(s)"
            for n in sorted(self.nodes.values(), key=lambda n: n.host)
        )
        lines = [f"Ray (`--ray {self.address}`), {len(self.nodes)} node(s): {nodes or 'none'}.  "]
        if len(self.nodes) > 1 and len({n.cpu for n in self.nodes.values()}) > 1:
            lines.append(
                "The nodes' CPU models differ: their vectorised code paths may change the last bits of a "
                "run, so a run need not match the same run on another model.  "
            )
        if self.retried:
            lines.append(f"Retried once after their worker died: {'; '.join(self.retried)}.  ")
        return lines


def cpu_model() -> str:
    """This machine's CPU model (``/proc/cpuinfo``'s model name, else the platform's processor)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.lower().startswith(("model name", "hardware", "cpu model")):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def _episode(task: Task) -> tuple[int, EpisodeResult, dict[str, str]]:
    """A Ray task: one episode in a single-threaded worker, with the node it ran on."""
    import ray

    single_thread()
    index, result = run_task(task)
    node = {"id": ray.get_runtime_context().get_node_id(), "host": socket.gethostname(), "cpu": cpu_model()}
    return index, result, node


def _init(ray: Any, address: str, cpus: int) -> None:
    env = {v: "1" for v in THREAD_VARS}
    pythonpath = os.environ.get("PYTHONPATH")
    if address == "local" and pythonpath:
        env["PYTHONPATH"] = pythonpath  # the same checkout in the local workers as in the driver
    common: dict[str, Any] = {
        "runtime_env": {"env_vars": env},
        "logging_level": logging.WARNING,
        "log_to_driver": logging.getLogger().getEffectiveLevel() <= logging.INFO,
    }
    if address == "local":
        ray.init(num_cpus=max(1, cpus), include_dashboard=False, **common)
    else:
        ray.init(address=address, **common)


def run_tasks_on_ray(
    order: Sequence[Task],
    *,
    address: str,
    cpus: int,
    accept: Callable[[int, int, EpisodeResult], None],
    report: ClusterReport | None = None,
) -> None:
    """Run ``order`` as Ray tasks, calling ``accept(done, index, result)`` as each finishes.

    ``address``: ``local`` (a Ray started here with ``cpus`` CPUs, or every core when ``cpus`` is 1),
    ``auto`` or a head's ``HOST:PORT`` / ``ray://HOST:PORT``. ``report`` receives the nodes and retries."""
    try:
        import ray
        from ray.exceptions import RayError, RayTaskError
    except ImportError:
        raise ValueError("--ray needs the ray package: pip install 'offroad-nav[cluster]'") from None
    report = report if report is not None else ClusterReport()
    report.address = address
    started = not ray.is_initialized()
    if started:
        _init(ray, address, cpus if cpus > 1 else (os.cpu_count() or 1))
    remote = ray.remote(num_cpus=1, max_retries=0)(_episode)
    try:
        pending = {remote.remote(task): task for task in order}
        retried: set[int] = set()
        done = 0
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            task = pending.pop(ready[0])
            index, spec, ref = task[0], task[1], task[2]
            try:
                index, result, node = ray.get(ready[0])
                use = report.nodes.setdefault(node["id"], NodeUse(node["host"], node["cpu"]))
                use.episodes += 1
            except RayTaskError as err:  # the task itself raised outside the episode (unpicklable input...)
                result = error_result(spec, ref, err.cause if err.cause is not None else err)
            except RayError as err:  # the worker or its node died
                if index not in retried:
                    retried.add(index)
                    what = f"{spec.label} {spec.world} {spec.goal} #{spec.run} ({type(err).__name__})"
                    log.warning("worker died running %s: retrying once", what)
                    report.retried.append(what)
                    pending[remote.remote(task)] = task
                    continue
                result = error_result(spec, ref, f"worker died twice: {type(err).__name__}")
            done += 1
            accept(done, index, result)
    finally:
        if started:
            ray.shutdown()
