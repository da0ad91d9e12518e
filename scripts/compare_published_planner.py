"""Time the published planner (TUMRT/sampling_based_3D_local_planning) and ours side by side, in one run.

One process, pinned to one core (os.sched_setaffinity) and one thread (OMP/MKL/OPENBLAS/NUMBA variables set
before numpy is imported, threadpoolctl and torch if present), times in alternating blocks:

  published: ``LocalSamplingPlanner.calc_trajectory`` with its 15 x 40 sample set doubled by the
             race-line-relative set (1200 candidates), 3 s horizon, 30 points, on its own LVMS track
             (experiment ex2_overtake_lvms_3d: race line as reference, dallaraAV21, global race line), with
             two opponents added;
  ours:      ``SamplingPlanner.plan`` on the scenario of ``hybrid-bench planner`` (the setup is
             hybrid_planner_ros.tools.bench_planner.planner_scenario, imported, not repeated here).

The comparable state follows our bench's recipe on each planner's own track and seed: the ego at a random
arc length (``--seed``) on the race line offset laterally by up to 1 m, at 90 % of the race line's speed,
heading along the race line, no acceleration; two opponents 30 m and 60 m ahead at +2 m and -2 m from the
race line, predicted at constant speed (80 % of the ego's) over 3 s at 0.1 s. The published planner's race
line (its offline global race line, ``calc_raceline``) is looked up once outside the timing, as our IRP is
built outside ours. Each cycle's CPU time (time.process_time) and wall time are recorded; JSON on stdout.

The published code is never copied into this repository: it is imported from ``--published`` at run time.
It needs casadi and pandas, which our requirements do not have, so it runs in a separate venv:

    # 1. the published source, outside this repository (any checkout of the public repository works)
    git clone https://github.com/TUMRT/sampling_based_3D_local_planning /tmp/published
    # 2. a venv with our numeric pins plus what the published planner imports (not our requirements)
    .venv/bin/python -m venv /tmp/pubvenv
    /tmp/pubvenv/bin/pip install numpy==2.4.6 numba==0.68.1 llvmlite==0.50.0 scipy==1.17.1 PyYAML==6.0.4 \\
        osqp==1.1.3 matplotlib==3.11.2 casadi pandas
    # 3. run from the repository root (our package is imported from this source tree)
    /tmp/pubvenv/bin/python scripts/compare_published_planner.py --published /tmp/published

Exits 2 with a one-line error when --published is missing, the path lacks the source, or it cannot be
imported (casadi or pandas missing: use the venv above).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

# One thread for every numeric library: set before numpy (or anything that imports it) is loaded.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS", "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"
os.environ.setdefault("MPLBACKEND", "Agg")  # the published track3D imports pyplot

import json  # noqa: E402
import subprocess  # noqa: E402
import time  # noqa: E402

REPO_ROOT = Path(__file__).resolve().parent.parent
EXPERIMENT = "ex2_overtake_lvms_3d"  # LVMS, race line as reference, relative generation, 15 x 40, 3 s, 30 points
PUBLISHED_FILES = (
    "src/sampling_based_planner.py",
    "src/track3D.py",
    "src/ggManager.py",
    "src/global_racing_line_planner.py",
    f"local_sampling_based/experiments/{EXPERIMENT}.yml",
)


def fail(message: str) -> None:
    print(f"compare_published_planner: error: {message}", file=sys.stderr)
    sys.exit(2)


def pin_to_one_core(core: int | None) -> int:
    allowed = sorted(os.sched_getaffinity(0))
    core = allowed[0] if core is None else core
    if core not in allowed:
        fail(f"--core {core} is not among this process's allowed cores {allowed}")
    os.sched_setaffinity(0, {core})
    return core


def limit_library_threads() -> None:
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:
        pass
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)
    if "numba" in sys.modules:
        sys.modules["numba"].set_num_threads(1)


def summary(cpu_s: list[float], wall_s: list[float]) -> dict:
    import numpy as np

    cpu, wall = 1e3 * np.asarray(cpu_s), 1e3 * np.asarray(wall_s)
    return {
        "n": int(cpu.size),
        "cpu_median_ms": round(float(np.median(cpu)), 4),
        "cpu_p95_ms": round(float(np.percentile(cpu, 95)), 4),
        "wall_median_ms": round(float(np.median(wall)), 4),
        "wall_p95_ms": round(float(np.percentile(wall, 95)), 4),
    }


def time_block(cycle, repeat: int, cpu: list[float], wall: list[float]) -> None:
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        cycle()
        w1, c1 = time.perf_counter(), time.process_time()
        cpu.append(c1 - c0)
        wall.append(w1 - w0)


# ---- the published planner: adapter around its classes, imported from the path given ----------------------


def published_scenario(root: Path, seed: int):
    """The published planner with the comparable state; returns (cycle, info)."""
    import numpy as np
    import yaml

    sys.path.insert(0, str(root / "src"))
    try:
        from ggManager import GGManager
        from global_racing_line_planner import GlobalRacinglinePlanner
        from sampling_based_planner import LocalSamplingPlanner
        from track3D import Track3D
    except ImportError as exc:
        fail(f"cannot import the published planner from {root / 'src'} ({exc}); run with the venv in this script's docstring")

    with open(root / "local_sampling_based" / "experiments" / f"{EXPERIMENT}.yml") as stream:
        experiment = yaml.safe_load(stream)
    params, params_sp, params_rp = experiment["params"], experiment["params_sp"], experiment["params_rp"]
    sampling = {"relative_generation": True, "n_samples": 15, "v_samples": 40, "horizon": 3.0, "num_samples": 30}
    for key, value in sampling.items():
        if params_sp.get(key) != value:
            fail(f"{EXPERIMENT}.yml has {key}={params_sp.get(key)!r}, expected {value!r}; not the published sample set")
    data = root / "data"
    with open(data / "vehicle_params" / f"params_{params['vehicle_name']}.yml") as stream:
        params.update(yaml.safe_load(stream))

    track = Track3D(path=str(data / "track_data_smoothed" / f"{params['track_name']}.csv"))
    gg = GGManager(gg_path=str(data / "gg_diagrams" / params["vehicle_name"] / "velocity_frame"), gg_margin=0.0)
    planner = LocalSamplingPlanner(params=params, track_handler=track, gg_handler=gg)
    raceline_planner = GlobalRacinglinePlanner(
        track_handler=track,
        horizon=params_rp["optimization_horizon"],
        racing_line=str(data / "global_racing_lines" / f"{params_rp['offline_raceline_name']}.csv"),
    )
    length = float(track.s[-1])

    # the comparable state (module docstring): our bench's recipe on the published track
    rng = np.random.default_rng(seed)
    s0 = float(rng.uniform(0.0, length))
    raceline = raceline_planner.calc_raceline(s=s0)
    n0 = float(raceline["n"][0]) + float(rng.uniform(-1.0, 1.0))
    v0 = 0.9 * float(raceline["V"][0])
    chi0 = float(raceline["chi"][0])
    omega_z = float(np.interp(s0, track.s, track.Omega_z, period=length))
    state = {
        "s": s0,
        "n": n0,
        "V": v0,
        "chi": chi0,
        "ax": 0.0,
        "ay": 0.0,
        "s_dot": v0 * np.cos(chi0) / (1.0 - n0 * omega_z),
        "n_dot": v0 * np.sin(chi0),
        "s_ddot": 0.0,
        "n_ddot": 0.0,
    }
    t_pred = np.arange(0.0, 3.05, 0.1)
    prediction = {}
    for i, (ahead, offset) in enumerate(((30.0, 2.0), (60.0, -2.0))):
        s_opp = np.mod(s0 + ahead + 0.8 * v0 * t_pred, length)
        n_opp = offset + np.interp(s_opp, raceline["s"], raceline["n"], period=length)
        prediction[i] = {"vehicle_id": i, "t": t_pred, "s": s_opp, "n": n_opp, "chi": np.zeros_like(t_pred)}
    kwargs = {
        key: params_sp[key]
        for key in (
            "relative_generation",
            "n_samples",
            "v_samples",
            "num_samples",
            "horizon",
            "safety_distance",
            "gg_abs_margin",
            "friction_check_2d",
        )
    }

    def cycle():
        return planner.calc_trajectory(state=state, prediction=prediction, raceline=raceline, **kwargs)

    def counts() -> dict:
        """Candidates and those passing its checks, read from the valid mask its selection gets (one extra call)."""
        seen = {}
        select = planner.get_optimal_trajectory_idx

        def spy(**kw):
            seen["candidates"], seen["feasible"] = int(kw["valid_array"].size), int(kw["valid_array"].sum())
            return select(**kw)

        planner.get_optimal_trajectory_idx = spy
        try:
            cycle()
        finally:
            del planner.get_optimal_trajectory_idx
        return seen

    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        commit = None
    info = {
        "path": str(root),
        "commit": commit,
        "experiment": EXPERIMENT,
        "track": params["track_name"],
        "s0_m": round(s0, 1),
        "v0_mps": round(v0, 2),
        "opponents": len(prediction),
        "counts": counts,
    }
    return cycle, info


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--published", help="checkout of TUMRT/sampling_based_3D_local_planning")
    parser.add_argument("--repeat", type=int, default=200, help="timed cycles of ours, in total")
    parser.add_argument("--published-repeat", type=int, default=50, help="timed cycles of the published one, in total")
    parser.add_argument("--warmup", type=int, default=5, help="untimed cycles of each first")
    parser.add_argument("--rounds", type=int, default=2, help="alternating blocks (ours, published) the cycles are split into")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--track", default="YasMarina", help="our track")
    parser.add_argument("--core", type=int, default=None, help="CPU to pin to (default: the first allowed)")
    args = parser.parse_args(argv)
    if not args.published:
        fail("--published PATH is required (a checkout of TUMRT/sampling_based_3D_local_planning)")
    root = Path(args.published).expanduser().resolve()
    missing = [name for name in PUBLISHED_FILES if not (root / name).is_file()]
    if missing:
        fail(f"{root} lacks the published planner's source ({', '.join(missing)})")
    if min(args.repeat, args.published_repeat, args.rounds) < 1 or args.warmup < 0:
        fail("--repeat, --published-repeat and --rounds must be >= 1 and --warmup >= 0")
    core = pin_to_one_core(args.core)

    if str(REPO_ROOT) not in sys.path:
        sys.path.insert(0, str(REPO_ROOT))
    from hybrid_planner_ros.tools.bench_planner import planner_scenario

    published_cycle, published_info = published_scenario(root, args.seed)
    ours = planner_scenario(args.track, args.seed)
    limit_library_threads()

    for _ in range(args.warmup):
        ours.cycle()
        published_cycle()
    cpu = {"ours": [], "published": []}
    wall = {"ours": [], "published": []}
    for r in range(args.rounds):
        time_block(ours.cycle, args.repeat // args.rounds + (r < args.repeat % args.rounds), cpu["ours"], wall["ours"])
        time_block(
            published_cycle, args.published_repeat // args.rounds + (r < args.published_repeat % args.rounds), cpu["published"], wall["published"]
        )

    result = ours.cycle()
    published = {key: value for key, value in published_info.items() if key != "counts"}
    published.update(published_info["counts"]())
    published.update(summary(cpu["published"], wall["published"]))
    our = {
        "track": args.track,
        "s0_m": round(ours.s0, 1),
        "v0_mps": round(ours.state.s_dot_mps, 2),
        "opponents": ours.predictions.n_opponents,
        "candidates": result.counts.total,
        "feasible": result.counts.feasible,
        "fallback": result.fallback,
    }
    our.update(summary(cpu["ours"], wall["ours"]))
    out = {
        "name": "compare_published_planner",
        "core": core,
        "threads": 1,
        "seed": args.seed,
        "rounds": args.rounds,
        "published": published,
        "ours": our,
        "ratio_cpu_median": round(published["cpu_median_ms"] / our["cpu_median_ms"], 1),
        "ratio_wall_median": round(published["wall_median_ms"] / our["wall_median_ms"], 1),
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
