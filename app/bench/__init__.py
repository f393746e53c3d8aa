"""The benchmark's application side: running episodes in parallel, the report, figures and progress."""

from __future__ import annotations

from app.bench.execute import references, run_specs
from app.bench.figures import figure_name, save_run_figures, with_oracle_references
from app.bench.paper import REFERENCE_LENGTHS, TABLE_I_AVERAGE, TABLE_IV_SPL
from app.bench.progress import ProgressBar
from app.bench.report import write_report
from app.bench.session import BenchOptions, run_benchmark

__all__ = [
    "REFERENCE_LENGTHS",
    "TABLE_IV_SPL",
    "TABLE_I_AVERAGE",
    "BenchOptions",
    "ProgressBar",
    "figure_name",
    "references",
    "run_benchmark",
    "run_specs",
    "save_run_figures",
    "with_oracle_references",
    "write_report",
]
