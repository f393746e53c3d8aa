"""The benchmark's application side: running episodes in parallel (processes or a Ray cluster), the report,
figures and progress, and parameter sweeps."""

from __future__ import annotations

from app.bench.cluster import ClusterReport
from app.bench.execute import references, run_specs
from app.bench.figures import figure_name, save_run_figures, with_oracle_references
from app.bench.paper import REFERENCE_LENGTHS, TABLE_I_AVERAGE, TABLE_IV_SPL
from app.bench.progress import ProgressBar
from app.bench.report import write_report
from app.bench.session import BenchOptions, run_benchmark
from app.bench.sweep import SweepOptions, run_sweep

__all__ = [
    "REFERENCE_LENGTHS",
    "TABLE_IV_SPL",
    "TABLE_I_AVERAGE",
    "BenchOptions",
    "ClusterReport",
    "ProgressBar",
    "SweepOptions",
    "figure_name",
    "references",
    "run_benchmark",
    "run_specs",
    "run_sweep",
    "save_run_figures",
    "with_oracle_references",
    "write_report",
]
