"""Training data for the value networks: simulated 3-car episodes of hybrid planners with fixed random thetas.

Episode k (k = 0 .. n-1) of a dataset:

* start states: scenario k of ``randomized_scenarios(ref, vehicle, RandomSettings(n_episodes=n,
  duration_s, seed=scenario_seed))`` (leader uniform on the lap, the others 15-40 m behind, 0.6-1.0 v_ref,
  random lateral offsets);
* every agent a drives the hybrid planner, ``SamplingPolicy(planner, w_strat, irp_provider=
  FixedThetaIRP(ref, theta_k,a))``, so its p_vel and IRP come from its own theta;
* collisions penalise speed (``CollisionMode.DATA_GENERATION``: rear car exp(-20 c), front exp(-5 c) per
  step of overlap c), with the episode log recorded;
* thetas from ``theta_chain(n, theta_seed)``: episode 0 draws all three uniformly in the Table I ranges;
  every later episode copies the previous one and redraws the theta of ONE agent (drawn uniformly), as
  alpha-RACER does, so consecutive episodes are unilateral deviations. The chain is drawn up front from
  the seed: episode k's thetas depend only on (seed, k) (the chain for n episodes is a prefix of the chain
  for more), whatever the sharding, the number of workers or where a run resumed.

Rows (one per sample time t = warmup_s, warmup_s + sample_period_s, ... while t + horizon_s <= duration):
the agents' s, d, speed and heading error at t (the log's states), the episode's thetas, and the target

    progress_m[a] = P_a(t + H) - P_a(t)        P_a: progress along s since the start (laps counted) [m]

i.e. the progress over H = horizon_s (5 s, alpha-RACER's 50 steps of 0.1 s), which already carries the
collision and off-track speed penalties. ``features.make_rows`` builds them (kappa looked up there).

Output folder: ``shard_XXXX.npz`` (``GameDataset``, ``shard_size`` consecutive episodes each), ``manifest.json``
(settings, seeds, counts, wall times) and ``progress.log``. A run skips shards that already load as valid
shards of the expected episodes, so an interrupted run resumes and gives the same data. Workers: local
processes (``workers``) or a Ray cluster (``ray_address``), through hybrid_planner_ros.batch; the per-episode
work is a pure function of (settings, k), so both give identical shards.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.batch import backend_text, check_workers, run_jobs
from hybrid_planner_ros.progress import Progress
from hybrid_planner_ros.jsonfiles import write_json_atomic
from hybrid_planner_ros.game.dataset import GameDataset, load_dataset  # noqa: F401 (load_dataset: re-exported for callers of datagen)
from hybrid_planner_ros.game.features import N_AGENTS, N_THETA, make_rows
from hybrid_planner_ros.game.irp import THETA_LOW, THETA_RANGE, Theta, load_irp_config
from hybrid_planner_ros.angles import wrap_angle
from hybrid_planner_ros.game.providers import FixedThetaIRP
from hybrid_planner_ros.planning.config import load_planner_config
from hybrid_planner_ros.sim import (
    CollisionMode,
    RandomSettings,
    SamplingPolicy,
    Simulator,
    cached_planner,
    cached_reference,
    cached_vehicle,
    episode_seeds,
    as_published_planner,
    load_sim_config,
    opponent_planner_config,
    randomized_scenarios,
)

# The manifest's format id, as first written (when this module lived in game/): kept so old manifests match.
MANIFEST_FORMAT = "hybrid_planner_ros.game.datagen"

FloatArray = NDArray[np.float64]
MANIFEST = "manifest.json"
PROGRESS_LOG = "progress.log"
SHARD_PATTERN = "shard_{:04d}.npz"
_CHAIN_TAG = 0x7E7A  # mixed into the theta chain's SeedSequence so it differs from the scenario draws


@dataclass(frozen=True)
class DatagenSettings:
    """Everything that determines a dataset (units in the names).

    episodes: number of episodes; seed: master seed (theta chain and episode seeds); scenario_seed: seed of
    the randomized start states (None: seed); duration_s: simulated time per episode; warmup_s: first
    sample time; sample_period_s: time between rows; horizon_s: progress horizon H of the targets;
    w_strat: weight of J_strat for every agent (the hybrid planner); shard_size: episodes per shard file;
    lookahead_m: kappa_ahead distance of the features; track: a vendored name or centre-line CSV path; planner_config /
    sim_config: YAML paths (None: config/sampling_planner.yaml's planner section, config/sim.yaml; the collision mode is set to
    data_generation and the log is recorded whatever the file says; every car drives the planner section with the sim file's
    opponent_planner_* keys laid over it, the published planner).
    """

    episodes: int = 2247
    seed: int = 0
    scenario_seed: int | None = None
    duration_s: float = 12.0
    warmup_s: float = 1.0
    sample_period_s: float = 0.5
    horizon_s: float = 5.0
    w_strat: float = 1.0
    shard_size: int = 50
    lookahead_m: float = 50.0
    track: str = "YasMarina"
    planner_config: str | None = None
    sim_config: str | None = None

    def __post_init__(self) -> None:
        for name in ("episodes", "seed", "shard_size"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < (0 if name == "seed" else 1):
                raise ValueError(f"DatagenSettings.{name} must be an integer >= {0 if name == 'seed' else 1}, got {value!r}")
        if self.scenario_seed is not None and (not isinstance(self.scenario_seed, int) or self.scenario_seed < 0):
            raise ValueError(f"DatagenSettings.scenario_seed must be an integer >= 0 or None, got {self.scenario_seed!r}")
        for name in ("duration_s", "sample_period_s", "horizon_s"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) > 0.0):
                raise ValueError(f"DatagenSettings.{name} must be > 0, got {getattr(self, name)}")
        if not (np.isfinite(self.warmup_s) and self.warmup_s >= 0.0):
            raise ValueError(f"DatagenSettings.warmup_s must be >= 0, got {self.warmup_s}")
        if not (np.isfinite(self.w_strat) and self.w_strat >= 0.0):
            raise ValueError(f"DatagenSettings.w_strat must be >= 0, got {self.w_strat}")
        if self.warmup_s + self.horizon_s > self.duration_s + 1e-9:
            raise ValueError(
                f"duration_s ({self.duration_s}) must be at least warmup_s + horizon_s "
                f"({self.warmup_s} + {self.horizon_s}) to give one row per episode"
            )

    @property
    def n_shards(self) -> int:
        return -(-self.episodes // self.shard_size)

    def shard_episodes(self, shard: int) -> range:
        """Episode indices of shard ``shard``."""
        return range(shard * self.shard_size, min((shard + 1) * self.shard_size, self.episodes))

    def sample_times_s(self) -> FloatArray:
        """Sample times t [s] of every episode: warmup_s + k sample_period_s while t + horizon_s <= duration_s."""
        n = int(np.floor((self.duration_s - self.horizon_s - self.warmup_s) / self.sample_period_s + 1e-9)) + 1
        return self.warmup_s + self.sample_period_s * np.arange(n, dtype=np.float64)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "DatagenSettings":
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in known})


def theta_chain(n_episodes: int, seed: int) -> FloatArray:
    """(n_episodes, 3, 4) thetas per episode and agent (module doc: one agent redrawn per episode).

    Draws from numpy's Generator on SeedSequence([seed, tag]): episode 0 all of u ~ U[0, 1]^(3x4); episode
    k > 0 the agent a_k ~ U{0, 1, 2} and its u ~ U[0, 1]^4; theta = THETA_LOW + u THETA_RANGE. Draws are
    sequential, so theta_chain(m, seed) is the first m episodes of theta_chain(n, seed) for m <= n.
    """
    if isinstance(n_episodes, bool) or not isinstance(n_episodes, int) or n_episodes < 1:
        raise ValueError(f"n_episodes must be an integer >= 1, got {n_episodes!r}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), _CHAIN_TAG]))
    u = np.empty((n_episodes, N_AGENTS, N_THETA))
    u[0] = rng.uniform(0.0, 1.0, (N_AGENTS, N_THETA))
    for k in range(1, n_episodes):
        u[k] = u[k - 1]
        agent = int(rng.integers(N_AGENTS))
        u[k, agent] = rng.uniform(0.0, 1.0, N_THETA)
    return THETA_LOW + u * THETA_RANGE


def deviating_agent(chain: FloatArray) -> NDArray[np.int64]:
    """(n,) the agent whose theta changed from episode k-1 to k (-1 for episode 0)."""
    changed = np.any(chain[1:] != chain[:-1], axis=2)
    out = np.full(chain.shape[0], -1, dtype=np.int64)
    out[1:] = np.where(changed.any(axis=1), np.argmax(changed, axis=1), -1)
    return out


# -- one episode (pure function of the settings and the episode index) ------------------------------------


def _episode_inputs(settings: DatagenSettings):
    """Per-process cached (ref, vehicle, scenarios, thetas, episode seeds, planner, sim config)."""
    key = tuple(sorted(settings.to_dict().items()))
    cached = _INPUTS.get(key)
    if cached is None:
        ref, vehicle = cached_reference(settings.track), cached_vehicle()
        scenario_seed = settings.seed if settings.scenario_seed is None else settings.scenario_seed
        scenarios = randomized_scenarios(
            ref, vehicle, RandomSettings(n_episodes=settings.episodes, n_opponents=N_AGENTS - 1, duration_s=settings.duration_s, seed=scenario_seed)
        )
        sim = as_published_planner(load_sim_config(settings.sim_config))
        # Every car of the data is one the simulator plans itself: the opponents' planner settings and prediction.
        planner_config = opponent_planner_config(load_planner_config(Path(settings.planner_config) if settings.planner_config else None), sim)
        planner = cached_planner(settings.track, planner_config)
        sim = replace(sim, collision_mode=CollisionMode.DATA_GENERATION, record_log=True)
        cached = (
            ref,
            vehicle,
            scenarios,
            theta_chain(settings.episodes, settings.seed),
            episode_seeds(settings.episodes, settings.seed),
            planner,
            sim,
        )
        _INPUTS.clear()
        _INPUTS[key] = cached
    return cached


_INPUTS: dict = {}


@dataclass(frozen=True)
class EpisodeRows:
    """Rows of one episode (make_rows dict) and its summary: collision events, off-track events, fallbacks."""

    episode: int
    rows: dict
    collision_events: int
    offtrack_events: int
    fallbacks: int


def simulate_episode(settings: DatagenSettings, episode: int) -> EpisodeRows:
    """Run episode ``episode`` (module doc) and turn its log into rows."""

    if not 0 <= episode < settings.episodes:
        raise ValueError(f"episode {episode} out of range for {settings.episodes} episodes")
    ref, vehicle, scenarios, chain, seeds, planner, sim = _episode_inputs(settings)
    scenario, thetas = scenarios[episode], chain[episode]
    policies = [
        SamplingPolicy(
            planner,
            w_strat=settings.w_strat,
            p_vel=float(thetas[a, 0]),
            irp_provider=FixedThetaIRP(ref, Theta.from_array(thetas[a], clip=True), load_irp_config()),
        )
        for a in range(scenario.n_agents)
    ]
    result = Simulator(ref, vehicle, scenario, policies, sim, seeds[episode]).run()
    log = result.log
    assert log is not None
    times = settings.sample_times_s()
    start = np.rint(times / sim.dt_s).astype(np.int64)
    end = np.rint((times + settings.horizon_s) / sim.dt_s).astype(np.int64)
    if end[-1] >= log.t_s.size:
        raise RuntimeError(f"episode {episode}: log of {log.t_s.size} steps is shorter than the last sample")
    psi = wrap_angle(log.yaw_rad[start] - ref.heading(log.s_m[start]))
    progress = log.progress_m[end] - log.progress_m[start]
    rows = make_rows(
        ref,
        log.s_m[start],
        log.d_m[start],
        np.maximum(log.v_mps[start], 0.0),
        psi,
        np.broadcast_to(thetas, (start.size, N_AGENTS, N_THETA)),
        progress,
        settings.lookahead_m,
        np.full(start.size, episode, dtype=np.int64),
    )
    m = result.metrics
    return EpisodeRows(episode, rows, int(sum(m.collision_events)) // 2, int(sum(m.offtrack_events)), int(sum(m.planner_fallbacks)))


def _simulate_job(job: tuple[DatagenSettings, int]) -> EpisodeRows:
    return simulate_episode(*job)


# -- shards, manifest, progress ---------------------------------------------------------------------------


def shard_path(out_dir: str | Path, shard: int) -> Path:
    return Path(out_dir) / SHARD_PATTERN.format(shard)


def shard_is_valid(path: Path, settings: DatagenSettings, shard: int) -> bool:
    """True when ``path`` loads as a GameDataset of the settings' track and lookahead whose episode ids are
    exactly the shard's episodes."""
    if not path.is_file():
        return False
    try:
        data = GameDataset.load(path)
    except (OSError, ValueError):
        return False
    expected = set(settings.shard_episodes(shard))
    return (
        data.track == settings.track
        and abs(data.lookahead_m - settings.lookahead_m) < 1e-9
        and set(np.unique(data.rows["episode"]).tolist()) == expected
        and len(data) == len(expected) * settings.sample_times_s().size
    )


def effective_configs(settings: DatagenSettings) -> dict:
    """The planner and simulator settings the episodes actually run with (the YAML files' contents, not
    their paths), so that a changed default in config/ is caught on resume like a changed option."""

    planner = load_planner_config(Path(settings.planner_config) if settings.planner_config else None)
    sim = as_published_planner(load_sim_config(settings.sim_config))
    return json.loads(json.dumps({"planner": asdict(planner), "sim": asdict(sim)}, default=str))


def _check_manifest(out_dir: Path, settings: DatagenSettings) -> dict | None:
    file = out_dir / MANIFEST
    if not file.is_file():
        return None
    try:
        manifest = json.loads(file.read_text())
        old = manifest["settings"]
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ValueError(f"{file}: not a readable dataset manifest ({err}); remove it or use another --out") from None
    if old != settings.to_dict():
        diff = sorted(k for k in set(old) | set(settings.to_dict()) if old.get(k) != settings.to_dict().get(k))
        raise ValueError(
            f"{out_dir} holds a dataset made with other settings ({', '.join(diff)} differ); use another --out or the same settings to resume"
        )
    old_configs, configs = manifest.get("effective_configs"), effective_configs(settings)
    if old_configs is not None and old_configs != configs:
        diff = sorted(
            f"{part}.{k}"
            for part in ("planner", "sim")
            for k in set(old_configs[part]) | set(configs[part])
            if old_configs[part].get(k) != configs[part].get(k)
        )
        raise ValueError(
            f"{out_dir} holds a dataset made with other planner/simulator settings ({', '.join(diff)} differ); "
            f"use another --out or restore those settings to resume"
        )
    return manifest


def generate(
    settings: DatagenSettings,
    out_dir: str | Path,
    workers: int = 2,
    ray_address: str | None = None,
    progress: bool = True,
    log: Callable[[str], None] | None = None,
) -> dict:
    """Generate (or resume) the dataset of ``settings`` into ``out_dir`` (module doc); returns the manifest.

    workers: local processes (1: this process); ray_address: run the episodes on that Ray cluster instead;
    progress: a progress bar / line on stderr. Shards that exist and are valid are skipped.
    """
    check_workers(workers)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    previous = _check_manifest(out, settings)
    done_shards = [k for k in range(settings.n_shards) if shard_is_valid(shard_path(out, k), settings, k)]
    todo = [k for k in range(settings.n_shards) if k not in set(done_shards)]
    episodes_done = sum(len(settings.shard_episodes(k)) for k in done_shards)
    tracker = Progress(settings.episodes, episodes_done, "hybrid-train data:", progress, out / PROGRESS_LOG)
    say = log or (lambda msg: None)
    backend = backend_text(workers, ray_address)
    tracker.log(
        f"start: {settings.episodes} episodes in {settings.n_shards} shards, {len(done_shards)} shard(s) valid already "
        f"({episodes_done} episodes), {len(todo)} to run on {backend}"
    )
    say(f"{len(done_shards)} of {settings.n_shards} shards exist and are valid; running {len(todo)} on {backend}")
    manifest = {
        "format": MANIFEST_FORMAT,
        "version": 1,
        "settings": settings.to_dict(),
        "status": "running",
        "scenario_seed": settings.seed if settings.scenario_seed is None else settings.scenario_seed,
        "sample_times_s": settings.sample_times_s().tolist(),
        "n_shards": settings.n_shards,
        "effective_configs": effective_configs(settings),
        "runs": list(previous.get("runs", [])) if previous else [],
    }
    write_json_atomic(out / MANIFEST, manifest, indent=2, sort_keys=True)
    jobs = [(settings, e) for k in todo for e in settings.shard_episodes(k)]
    pending: dict[int, dict[int, EpisodeRows]] = {k: {} for k in todo}
    summary = {"collision_events": 0, "offtrack_events": 0, "fallbacks": 0}
    start = time.perf_counter()
    results = run_jobs(_simulate_job, jobs, workers, ray_address)
    for item in results:
        shard = item.episode // settings.shard_size
        pending[shard][item.episode] = item
        for key in summary:
            summary[key] += getattr(item, key)
        tracker.update()
        if len(pending[shard]) == len(settings.shard_episodes(shard)):
            _write_shard(out, settings, shard, pending.pop(shard))
            tracker.log(f"shard {shard:04d} written; {tracker.line()}")
    wall = time.perf_counter() - start
    shards = [shard_path(out, k) for k in range(settings.n_shards)]
    rows = sum(len(GameDataset.load(p)) for p in shards)
    run = {
        "started": time.strftime("%Y-%m-%dT%H:%M:%S", time.localtime(time.time() - wall)),
        "wall_time_s": round(wall, 2),
        "episodes_run": len(jobs),
        "backend": backend,
        **summary,
        "episodes_per_min": round(60.0 * len(jobs) / wall, 2) if jobs and wall > 0 else None,
    }
    manifest.update(
        {
            "status": "complete",
            "rows": rows,
            "episodes": settings.episodes,
            "shards": [p.name for p in shards],
            "runs": manifest["runs"] + [run],
            "wall_time_s_total": round(sum(r["wall_time_s"] for r in manifest["runs"] + [run]), 2),
        }
    )
    write_json_atomic(out / MANIFEST, manifest, indent=2, sort_keys=True)
    tracker.log(f"done: {rows} rows, this run {wall:.1f} s for {len(jobs)} episodes")
    return manifest


def _write_shard(out: Path, settings: DatagenSettings, shard: int, items: dict[int, EpisodeRows]) -> Path:

    ref = cached_reference(settings.track)
    parts = [GameDataset.from_rows(items[e].rows, settings.track, ref.length_m, settings.lookahead_m) for e in sorted(items)]
    data = GameDataset.concatenate(parts)
    final = shard_path(out, shard)
    tmp = final.with_name(final.stem + ".tmp.npz")
    data.save(tmp)
    os.replace(tmp, final)
    return final
