"""Evaluation of the hybrid planner against the paper (T1/T5 defences, the Table II ablation, runtime) and
the situation-aware w_strat schedule; the `hybrid-eval` command is tools/eval_cli.py (docs/evaluation.md)."""

from hybrid_planner_ros.eval.recording import RecordingIRP, TimedPlanner
from hybrid_planner_ros.eval.runner import CACHE_VERSION, EvalContext, EvalSpec, cache_key, metrics_from_entry, run_config, run_episode_job
from hybrid_planner_ros.eval.stats import bootstrap_ci, percentiles_ms

__all__ = [
    "CACHE_VERSION",
    "EvalContext",
    "EvalSpec",
    "RecordingIRP",
    "TimedPlanner",
    "bootstrap_ci",
    "cache_key",
    "metrics_from_entry",
    "percentiles_ms",
    "run_config",
    "run_episode_job",
]
