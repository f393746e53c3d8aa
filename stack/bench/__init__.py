"""The paper's benchmark: metrics (SR, SPL, DR), oracle reference paths, the episode protocol, records and
the diagnosis of a failed run."""

from __future__ import annotations

from stack.bench.diagnosis import Cause, Diagnosis, diagnose
from stack.bench.episode import EpisodeHooks, jittered_world, run_episode
from stack.bench.metrics import (
    CellMetrics,
    RunScore,
    aggregate,
    distance_ratio,
    is_success,
    mean_metrics,
    project_onto,
    reference_progress,
    spl_term,
)
from stack.bench.oracle import (
    OracleConfig,
    OracleError,
    OraclePath,
    cache_dir,
    compute_oracle_path,
    oracle_grid,
    oracle_path,
    world_digest,
)
from stack.bench.protocol import (
    ABLATION_VARIANTS,
    CONFIG_NAMES,
    DEFAULT_CONFIGS,
    ConfigName,
    EpisodeSpec,
    Protocol,
    config_label,
    episode_specs,
    run_seed,
    stack_config,
    start_jitter,
)
from stack.bench.results import EpisodeResult, Outcome, deterministic_line, read_jsonl, summarize

__all__ = [
    "ABLATION_VARIANTS",
    "CONFIG_NAMES",
    "DEFAULT_CONFIGS",
    "Cause",
    "CellMetrics",
    "ConfigName",
    "Diagnosis",
    "EpisodeHooks",
    "EpisodeResult",
    "EpisodeSpec",
    "OracleConfig",
    "OracleError",
    "OraclePath",
    "Outcome",
    "Protocol",
    "RunScore",
    "aggregate",
    "cache_dir",
    "compute_oracle_path",
    "config_label",
    "deterministic_line",
    "diagnose",
    "distance_ratio",
    "episode_specs",
    "is_success",
    "jittered_world",
    "mean_metrics",
    "oracle_grid",
    "oracle_path",
    "project_onto",
    "read_jsonl",
    "reference_progress",
    "run_episode",
    "run_seed",
    "spl_term",
    "stack_config",
    "start_jitter",
    "summarize",
    "world_digest",
]
