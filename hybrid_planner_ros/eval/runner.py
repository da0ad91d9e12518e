"""Evaluation configurations, their episodes over worker processes, and the per-configuration cache.

An ``EvalSpec`` says how the ego drives (agents 1.. are always the baseline planner, w_strat = 0, the
scenario's p_vel, with the opponents' planner settings: config/sampling_planner.yaml's ``planner`` with
config/sim.yaml's ``opponent_planner_*`` laid over it, sim.config.opponent_planner_config). The ego drives
its own planner settings, or with ``baseline_planner`` the opponents' and their prediction (the published
planner: the studies' baseline row):

* guidance "none": the baseline planner (no IRP, the scenario's p_vel);
* guidance "game": ``GameIRP`` (theta* by ascent on the learned potential, warm-started) gives the IRP and,
  with ``strategy_speed``, p_vel = theta*.p_vel (else the scenario's p_vel: the IRP-only variant);
* guidance "fixed": ``FixedThetaIRP`` with one fixed theta (the preliminary stand-in for the model);
* w_strat fixed, or scaled per call by a ``WStratSchedule`` (``schedule``: w = w_strat f).

Episodes run exactly as ``sim.run_episodes`` runs them: episode k of a set gets ``episode_seeds(n, seed)[k]``
and a fresh set of policies, built inside the worker from the process caches (track, planner, model), so a
result does not depend on the number of workers (tested against run_episodes). The runner has its own
process pool because it also returns, per episode, the timing of the ego's planner calls and IRP calls and
reports progress while the set runs; the wrappers that time the calls (``recording.py``) only read the clock.

Cache: ``<cache_dir>/<study>/<spec.name>.json`` holds the key (a SHA-256 of the spec, the context that
changes results: track, planner and simulator settings, model file hash or fixed theta, every scenario, the
seed, CACHE_VERSION), the settings in clear, and one entry per finished episode (metrics, diagnostics,
timings, and every new ego contact: the simulator's ContactEvent with the ego's guidance at its last replan
before it, ``irp_shift_m`` (RecordingIRP.shift_m; None without guidance) and ``w_strat``). A configuration
whose file has the same key and every episode is skipped; a partial file (an interrupted run, saved every
``checkpoint_every`` episodes) resumes with the missing episodes only.
Source code is not part of the key: bump CACHE_VERSION or pass ``force`` after a change of behaviour.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from hybrid_planner_ros.batch import backend_text, check_workers, run_jobs
from hybrid_planner_ros.progress import Progress
from hybrid_planner_ros.jsonfiles import write_json_atomic
from hybrid_planner_ros.eval.contacts import guidance_at
from hybrid_planner_ros.eval.recording import RecordingIRP, TimedPlanner
from hybrid_planner_ros.planning.config import PlannerConfig, load_planner_config
from hybrid_planner_ros.planning.schedule import WStratSchedule
from hybrid_planner_ros.sim.config import SimConfig, as_published_planner, opponent_planner_config
from hybrid_planner_ros.sim.metrics import EpisodeMetrics
from hybrid_planner_ros.sim.policies import IRPProvider, SamplingPolicy
from hybrid_planner_ros.sim.runner import cached_planner, cached_reference, cached_vehicle, episode_seeds
from hybrid_planner_ros.sim.scenarios import Scenario
from hybrid_planner_ros.sim.simulator import Simulator

CACHE_VERSION = 2  # 2: entries carry "contacts" (every new ego contact, sim/contacts.py, with the ego's guidance then)
GUIDANCE = ("none", "game", "fixed")
MIDDLE_THETA = (0.975, 0.65, 0.255, 0.5)  # the middle of every Table I range (p_vel, p_amp, p_decay, p_block)


@dataclass(frozen=True)
class EvalSpec:
    """How the ego drives in one configuration (module doc). ``name`` is the cache file's stem; ``extra``: a
    row that explains a result rather than one of the study's own (run only with --extras). Neither the
    label nor ``extra`` enters the cache key."""

    name: str
    w_strat: float = 0.0
    guidance: str = "none"
    strategy_speed: bool = True
    schedule: WStratSchedule | None = None
    label: str = ""
    extra: bool = False
    baseline_planner: bool = False  # the ego drives the opponents' planner settings and prediction, not its own (module doc)

    def __post_init__(self) -> None:
        if self.guidance not in GUIDANCE:
            raise ValueError(f"guidance must be one of {GUIDANCE}, got {self.guidance!r}")
        if not (math.isfinite(self.w_strat) and self.w_strat >= 0.0):
            raise ValueError(f"w_strat must be finite and >= 0, got {self.w_strat}")
        if not self.name or any(c in self.name for c in "/\\ "):
            raise ValueError(f"spec name must be a plain file stem, got {self.name!r}")

    def as_dict(self) -> dict:
        d = asdict(self)
        d.pop("label")
        d.pop("extra")
        d.pop("baseline_planner")  # its effect is the planner and prediction settings the cache key holds
        return d


@dataclass(frozen=True)
class EvalContext:
    """What every episode of a study shares: the track, the settings files, the guidance's model or theta,
    the simulator settings, and what to record (the state log; IRPs every ``irp_record_period_s``, 0: none)."""

    track: str = "YasMarina"
    model_path: str | None = None
    fixed_theta: tuple[float, float, float, float] = MIDDLE_THETA
    planner_config_path: str | None = None
    irp_config_path: str | None = None
    sim_config: SimConfig = field(default_factory=SimConfig)
    ego_planner_config_path: str | None = None  # the ego's planner settings, where they differ from every car's
    record_log: bool = False
    irp_record_period_s: float = 0.0


# -- per-process caches ------------------------------------------------------------------------------------


@lru_cache(maxsize=4)
def _planner_config(path: str | None) -> PlannerConfig:
    return load_planner_config(Path(path) if path else None)


def opponents_planner_config(context: EvalContext) -> PlannerConfig:
    """The planner settings of agents 1.. (module doc)."""
    return opponent_planner_config(_planner_config(context.planner_config_path), context.sim_config)


def ego_planner_config(spec: EvalSpec, context: EvalContext) -> PlannerConfig:
    """The ego's planner settings: its own file's (``ego_planner_config_path``, else every car's file), or
    with ``spec.baseline_planner`` the opponents'."""
    if spec.baseline_planner:
        return opponents_planner_config(context)
    return _planner_config(context.ego_planner_config_path or context.planner_config_path)


def episode_sim_config(spec: EvalSpec, context: EvalContext) -> SimConfig:
    """The simulator settings of the spec's episodes: the context's, or with ``spec.baseline_planner`` those
    with the ego predicting as the opponents do (the published planner has none of the ego's own parts)."""
    return as_published_planner(context.sim_config) if spec.baseline_planner else context.sim_config


@lru_cache(maxsize=4)
def _ascent_config(path: str | None):
    from hybrid_planner_ros.game.inference import load_ascent_config

    return load_ascent_config(Path(path) if path else None)


@lru_cache(maxsize=2)
def cached_model(path: str):
    """The GameModel at ``path``, loaded once per process."""
    from hybrid_planner_ros.game.model import GameModel

    return GameModel.load(path)


@lru_cache(maxsize=8)
def file_sha256(path: str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def warm_caches(context: EvalContext, specs: Sequence[EvalSpec]) -> None:
    """Build the track, planner and model in this process, so that forked workers share them."""
    for config in {opponents_planner_config(context), *(ego_planner_config(s, context) for s in specs)}:
        cached_planner(context.track, config)
    cached_vehicle()
    if any(s.guidance == "game" for s in specs):
        if not context.model_path or not Path(context.model_path).is_file():
            raise FileNotFoundError(f"model file not found: {context.model_path}")
        cached_model(str(context.model_path))


# -- one episode ---------------------------------------------------------------------------------------------


def _provider(spec: EvalSpec, context: EvalContext, scenario: Scenario):
    if spec.guidance == "none":
        return None
    ref = cached_reference(scenario.track_name)
    if spec.guidance == "game":
        from hybrid_planner_ros.game.providers import GameIRP

        inner: IRPProvider = GameIRP(cached_model(str(context.model_path)), ref, ascent_config=_ascent_config(context.irp_config_path))
    else:
        from hybrid_planner_ros.game.irp import Theta
        from hybrid_planner_ros.game.providers import FixedThetaIRP

        inner = FixedThetaIRP(ref, Theta(*context.fixed_theta), _ascent_config(context.irp_config_path).irp)
    own_p_vel = float(scenario.p_vel[0])
    return RecordingIRP(inner, context.irp_record_period_s, None if spec.strategy_speed else own_p_vel, default_p_vel=own_p_vel, lap_m=ref.length_m)


def _ms(values: Sequence[float]) -> list[float]:
    return [round(1e3 * float(v), 4) for v in values]


def _finite(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    return value


def _contacts(contacts, provider: RecordingIRP | None, timed: TimedPlanner, dt_s: float) -> list[dict]:
    """The cache entries of the episode's contacts: each event's fields, and the IRP shift and w_strat of the
    ego's last replan before the step it began in (irp_shift_m None: the ego has no guidance)."""
    out = []
    for c in contacts:
        shift: float | None
        w: float | None
        if provider is None:
            shift, w = None, 0.0
        else:
            shift = guidance_at(c.t_s, provider.call_t_s, provider.shift_m, dt_s)
            w = guidance_at(c.t_s, provider.call_t_s, timed.w_strat, dt_s)  # one plan per provider call
            shift = None if shift is None else round(shift, 4)
            w = None if w is None else round(w, 4)
        out.append({**c.as_dict(), "irp_shift_m": shift, "w_strat": w})
    return out


def run_episode_job(job: tuple[int, Scenario, int, EvalSpec, EvalContext]) -> dict:
    """Run episode ``index`` of a set: returns its cache entry (metrics, diagnostics, timings, optional log)."""
    index, scenario, seed, spec, context = job
    ref, vehicle = cached_reference(scenario.track_name), cached_vehicle()
    planner = cached_planner(scenario.track_name, opponents_planner_config(context))
    timed = TimedPlanner(cached_planner(scenario.track_name, ego_planner_config(spec, context)))
    provider = _provider(spec, context, scenario)
    ego = SamplingPolicy(timed, w_strat=spec.w_strat, p_vel=scenario.p_vel[0], irp_provider=provider, schedule=spec.schedule)
    policies = [ego] + [SamplingPolicy(planner, w_strat=0.0, p_vel=scenario.p_vel[k]) for k in range(1, scenario.n_agents)]
    config = replace(episode_sim_config(spec, context), record_log=context.record_log, ego_index=0)
    result = Simulator(ref, vehicle, scenario, policies, config, seed).run()
    entry: dict = {
        "index": index,
        "scenario": scenario.name,
        "seed": int(seed),
        "metrics": _finite(asdict(result.metrics)),
        "plan_ms": _ms(timed.plan_times_s),
        "evasive_plans": timed.evasive_plans,
        "contacts": _contacts(result.contacts, provider, timed, config.dt_s),
    }
    if provider is not None:
        entry["irp_ms"] = _ms(provider.call_times_s)
        entry["mean_p_vel"] = round(float(np.mean(provider.p_vel)), 5) if provider.p_vel else None
        entry["irp_active_frac"] = round(float(np.mean(provider.active)), 5) if provider.active else 0.0
        inner = provider.provider
        if hasattr(inner, "solve_times_s"):
            entry["solve_ms"] = _ms(inner.solve_times_s)
            entry["iterations"] = [int(v) for v in inner.iterations]
        if provider.records:
            entry["irps"] = provider.records
    if spec.schedule is not None:
        w = np.asarray(timed.w_strat)
        entry["mean_w_strat"] = float(w.mean()) if w.size else 0.0
        entry["active_w_frac"] = float(np.mean(w > 0.0)) if w.size else 0.0
    if result.log is not None:
        log = result.log
        entry["log"] = {
            name: np.round(getattr(log, name), 4).tolist() for name in ("t_s", "x_m", "y_m", "yaw_rad", "v_mps", "s_m", "d_m", "progress_m")
        }
        if provider is not None:  # the guidance at each of the ego's plans (one plan per provider call)
            entry["log"]["ego_guidance"] = {
                "t_s": [round(t, 4) for t in provider.call_t_s],
                "p_vel": [round(v, 5) for v in provider.p_vel],
                "irp_shift_m": [round(v, 4) for v in provider.shift_m],
                "w_strat": [round(w, 5) for w in timed.w_strat],
            }
    return entry


def metrics_from_entry(entry: dict) -> EpisodeMetrics:
    """The EpisodeMetrics of a cache entry (None distances back to inf)."""
    m = dict(entry["metrics"])
    for key in ("min_centre_distance_m", "min_clearance_m"):
        if m[key] is None:
            m[key] = math.inf
    for key in ("collision_events", "progress_m", "offtrack_events", "planner_fallbacks"):
        m[key] = tuple(m[key])
    return EpisodeMetrics(**m)


# -- a configuration over a set, with its cache ----------------------------------------------------------


# Planner settings added after the studies' caches were made, each with the value that runs as the code before
# it did: at that value a setting is left out of the key, so that those caches stay valid.
KEY_NEUTRAL_PLANNER_SETTINGS = {
    "collision_prediction_fallback": False,
    "collision_rejoin_speed_ratio": 0.0,
    "collision_brake_decel_mps2": 0.0,
    "evasive_lateral_s": 0.0,
    "collision_heading_footprint": False,
    "collision_ego_heading_footprint": False,
    "collision_closing_time_s": 0.0,
    "collision_latest_contact": False,
    "evasive_brake_decel_mps2": 0.0,
    "fallback_keep_clear": False,
}


# The same for the prediction's settings (the sim config's ``prediction`` and ``opponents_prediction``).
KEY_NEUTRAL_PREDICTION_SETTINGS = {"brake_hold_s": 0.0}


def _without_neutral(settings: dict, neutral: dict) -> dict:
    """``settings`` less the fields of ``neutral`` that are at their neutral value."""
    return {k: v for k, v in settings.items() if not (k in neutral and v == neutral[k])}


def keyed_prediction_settings(settings: dict | None) -> dict | None:
    """A PredictionConfig's dict as the cache key holds it: less the neutral fields at their neutral value."""
    return None if settings is None else _without_neutral(settings, KEY_NEUTRAL_PREDICTION_SETTINGS)


def keyed_planner_settings(config) -> dict:
    """A PlannerConfig as the cache key holds it: its fields, less the neutral ones at their neutral value."""
    return _without_neutral(asdict(config), KEY_NEUTRAL_PLANNER_SETTINGS)


def cache_key(spec: EvalSpec, context: EvalContext, scenarios: Sequence[Scenario], seed: int) -> tuple[str, dict]:
    """(SHA-256 key, the settings it hashes) of one configuration on one set (module doc)."""
    guidance: dict = {"kind": spec.guidance}
    if spec.guidance == "game":
        guidance["model_sha256"] = file_sha256(str(context.model_path))
        guidance["model_path"] = str(context.model_path)
    elif spec.guidance == "fixed":
        guidance["theta"] = list(context.fixed_theta)
    if spec.guidance != "none":
        guidance["ascent_config"] = json.loads(json.dumps(asdict(_ascent_config(context.irp_config_path)), default=str))
    opponents, ego = (keyed_planner_settings(c) for c in (opponents_planner_config(context), ego_planner_config(spec, context)))
    sim_settings = json.loads(json.dumps(asdict(replace(episode_sim_config(spec, context), record_log=context.record_log)), default=str))
    sim_settings.pop("opponent_planner")  # held by planner_config, the opponents' settings it makes
    for name in ("prediction", "opponents_prediction"):
        sim_settings[name] = keyed_prediction_settings(sim_settings[name])
    settings = {
        "cache_version": CACHE_VERSION,
        "spec": spec.as_dict(),
        "track": context.track,
        "guidance": guidance,
        "seed": int(seed),
        "planner_config": opponents,
        "sim_config": sim_settings,
        "irp_record_period_s": context.irp_record_period_s,
        "n_episodes": len(scenarios),
    }
    if ego != opponents:  # only when they differ, so that the keys of the caches before it stay valid
        settings["ego_planner_config"] = ego
    hashed = {**settings, "scenarios": [json.loads(json.dumps(asdict(s), default=str)) for s in scenarios]}
    digest = hashlib.sha256(json.dumps(hashed, sort_keys=True, default=str).encode()).hexdigest()
    return digest, settings


def run_config(
    study: str,
    spec: EvalSpec,
    scenarios: Sequence[Scenario],
    context: EvalContext,
    seed: int = 0,
    workers: int = 2,
    cache_dir: str | Path = "runs/eval",
    force: bool = False,
    progress: bool = True,
    checkpoint_every: int = 20,
    log: Callable[[str], None] | None = None,
    cached_only: bool = False,
    ray_address: str | None = None,
) -> dict | None:
    """Run (or load from the cache) one configuration on ``scenarios``; returns the cache document
    {key, settings, complete, wall_time_s, cached, episodes: [entry, ...] in set order}. With ``cached_only``
    nothing runs: the document if the cache is complete, else None. Episodes run on ``workers`` local
    processes or on the Ray cluster at ``ray_address`` (hybrid_planner_ros.batch); the results are the same."""
    check_workers(workers)
    key, settings = cache_key(spec, context, scenarios, seed)
    path = Path(cache_dir) / study / f"{spec.name}.json"
    done: dict[int, dict] = {}
    previous_wall = 0.0
    if path.is_file() and not force:
        try:
            document = json.loads(path.read_text())
        except (OSError, ValueError):
            document = {}
        if document.get("key") == key:
            done = {int(e["index"]): e for e in document.get("episodes", [])}
            previous_wall = float(document.get("wall_time_s", 0.0))
            if len(done) == len(scenarios):
                document["cached"] = True
                if log:
                    log(f"{study}/{spec.name}: cached ({len(done)} episodes, {path})")
                return document
    if cached_only:
        return None
    seeds = episode_seeds(len(scenarios), seed)
    jobs = [(k, sc, s, spec, context) for k, (sc, s) in enumerate(zip(scenarios, seeds)) if k not in done]
    if log:
        log(f"{study}/{spec.name}: running {len(jobs)} of {len(scenarios)} episodes on {backend_text(min(workers, len(jobs)), ray_address)}")
    meter = Progress(len(scenarios), len(done), f"hybrid-eval: [{study}/{spec.name}]", progress)
    start = time.perf_counter()

    def save(complete: bool) -> dict:
        document = {
            "key": key,
            "settings": settings,
            "complete": complete,
            "cached": False,
            "wall_time_s": round(previous_wall + time.perf_counter() - start, 3),
            "episodes": [done[k] for k in sorted(done)],
        }
        write_json_atomic(path, document)
        return document

    warm_caches(context, [spec])
    new = 0
    for entry in run_jobs(run_episode_job, jobs, workers, ray_address):
        done[entry["index"]] = entry
        new += 1
        meter.update()
        if new % checkpoint_every == 0:
            save(False)
    return save(True)
