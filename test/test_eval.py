"""Tests of the evaluation (hybrid_planner_ros.eval, hybrid-eval): bootstrap intervals, the w_strat schedule,
the result file's schema, the cache (resume and skip), determinism and equality with sim.run_episodes.
Tiny sets only: 2 episodes of 2 s."""

from __future__ import annotations

import json
from dataclasses import asdict, replace

import numpy as np
import pytest

from hybrid_planner_ros.eval.runner import KEY_NEUTRAL_PLANNER_SETTINGS, EvalContext, EvalSpec, keyed_planner_settings, cache_key, run_config
from hybrid_planner_ros.errors import ConfigError
from hybrid_planner_ros.planning.schedule import load_schedule
from hybrid_planner_ros.eval.stats import bootstrap_ci, percentiles_ms
from hybrid_planner_ros.sim import BaselinePolicyFactory, cached_reference, cached_vehicle, randomized_scenarios, run_episodes


@pytest.fixture(scope="module")
def tiny_set():
    ref = cached_reference("YasMarina")
    return [replace(s, duration_s=2.0) for s in randomized_scenarios(ref, cached_vehicle())[:2]]


# -- bootstrap -----------------------------------------------------------------------------------------------


def test_bootstrap_constant_data_gives_a_point():
    assert bootstrap_ci(np.full(50, 3.0), "mean", 500, seed=1) == (3.0, 3.0)
    assert bootstrap_ci(np.ones(20), "sum", 500, seed=1) == (20.0, 20.0)


def test_bootstrap_matches_the_normal_approximation_on_a_known_case():
    # 100 zeros and 100 ones: mean 0.5, standard error sqrt(0.25 / 200) = 0.0354, 95 % half-width 0.0693
    x = np.r_[np.zeros(100), np.ones(100)]
    low, high = bootstrap_ci(x, "mean", 4000, 0.95, seed=0)
    assert low == pytest.approx(0.5 - 0.0693, abs=0.012) and high == pytest.approx(0.5 + 0.0693, abs=0.012)
    # the count of ones: 100 +- 1.96 * sqrt(200 * 0.25) = 100 +- 13.9
    low, high = bootstrap_ci(x, "sum", 4000, 0.95, seed=0)
    assert low == pytest.approx(86.1, abs=2.5) and high == pytest.approx(113.9, abs=2.5)
    assert bootstrap_ci(x, "mean", 1000, seed=7) == bootstrap_ci(x, "mean", 1000, seed=7)


def test_bootstrap_rejects_bad_input():
    for bad in ([], [np.nan, 1.0], np.ones((2, 2))):
        with pytest.raises(ValueError):
            bootstrap_ci(bad)
    with pytest.raises(ValueError):
        bootstrap_ci([1.0], "median")
    with pytest.raises(ValueError):
        bootstrap_ci([1.0], level=1.0)


def test_percentiles_ms():
    p = percentiles_ms(np.arange(1, 101, dtype=float))
    assert p["n"] == 100 and p["median_ms"] == 50.5 and p["max_ms"] == 100.0 and p["p99_ms"] == pytest.approx(99.01)
    assert percentiles_ms([]) == {}


# -- schedule ------------------------------------------------------------------------------------------------


def test_schedule_is_high_when_close_behind_and_closing_or_close_ahead_and_low_otherwise():
    sch = replace(load_schedule(), behind_range_m=40.0, ahead_range_m=30.0, closing_ref_mps=5.0, closing_offset_mps=1.0)
    # close behind and closing fast: full weight
    assert sch.weight(1e4, 100.0, 50.0, [99.0], [60.0], 5000.0) == pytest.approx(1e4 * (1 - 1 / 40))
    # behind and closing: more weight the closer and the faster
    assert sch.factor([-10.0], [4.0]) > sch.factor([-30.0], [4.0]) > 0.0
    assert sch.factor([-10.0], [4.0]) > sch.factor([-10.0], [1.0]) > 0.0
    # behind but dropping back faster than the offset: nothing
    assert sch.factor([-5.0], [-2.0]) == 0.0
    # close ahead: weight regardless of speeds; far away either side: nothing
    assert sch.factor([5.0], [-20.0]) == pytest.approx(1 - 5 / 30)
    assert sch.factor([45.0], [0.0]) == 0.0 and sch.factor([-45.0], [20.0]) == 0.0
    # several opponents: the most pressing one; no opponent: nothing
    assert sch.factor([-30.0, 3.0], [2.0, 0.0]) == pytest.approx(0.9)
    assert sch.weight(10.0, 0.0, 50.0, [], [], 5000.0) == 0.0
    # off: the fixed weight
    assert replace(sch, enabled=False).weight(10.0, 0.0, 50.0, [], [], 5000.0) == 10.0
    with pytest.raises(ConfigError, match="behind_range_m"):
        replace(sch, behind_range_m=0.0)


def test_schedule_safety_rules_alongside_and_no_brake_test():
    sch = replace(
        load_schedule(),
        behind_range_m=40.0,
        ahead_range_m=30.0,
        closing_ref_mps=5.0,
        closing_offset_mps=1.0,
        alongside_gap_m=0.0,
        behind_min_p_vel=0.0,
    )
    beside = replace(sch, alongside_gap_m=6.0)
    # a car beside the ego (|gap| < A), whichever side along s: no strategic term, even with another car behind
    assert sch.factor([-3.0, -20.0], [0.0, 5.0]) > 0.0
    assert beside.factor([-3.0, -20.0], [0.0, 5.0]) == 0.0 and beside.factor([4.0], [0.0]) == 0.0
    assert beside.factor([-7.0], [5.0]) == sch.factor([-7.0], [5.0]) > 0.0  # just beyond A: unchanged
    fading = replace(sch, alongside_gap_m=6.0, clear_gap_m=16.0)  # from 0 at A to full at F, by the nearest car
    assert fading.factor([-11.0], [5.0]) == pytest.approx(0.5 * sch.factor([-11.0], [5.0]))
    assert fading.factor([-5.0, -20.0], [0.0, 5.0]) == 0.0 and fading.factor([17.0], [0.0]) == sch.factor([17.0], [0.0])
    # no brake test: a slow speed strategy is floored while a car behind counts, not otherwise
    floor = replace(sch, behind_min_p_vel=1.0)
    assert sch.speed_scale(0.9, 100.0, 40.0, [90.0], [45.0], 5000.0) == 0.9
    assert floor.speed_scale(0.9, 100.0, 40.0, [90.0], [45.0], 5000.0) == 1.0
    assert floor.speed_scale(1.05, 100.0, 40.0, [90.0], [45.0], 5000.0) == 1.05  # a faster strategy is kept
    assert floor.speed_scale(0.9, 100.0, 40.0, [90.0], [30.0], 5000.0) == 0.9  # the car behind drops back
    assert floor.speed_scale(0.9, 100.0, 40.0, [110.0], [30.0], 5000.0) == 0.9  # only a car ahead
    assert floor.speed_scale(0.9, 2.0, 40.0, [4995.0], [45.0], 5000.0) == 1.0  # behind across the finish line
    assert replace(floor, enabled=False).speed_scale(0.9, 100.0, 40.0, [90.0], [45.0], 5000.0) == 0.9
    # R_ahead = 0: a car ahead never counts, a car behind as before
    blocks_only = replace(sch, ahead_range_m=0.0)
    assert blocks_only.factor([0.0, 5.0, 20.0], [0.0, 0.0, 0.0]) == 0.0
    assert blocks_only.factor([5.0, -10.0], [0.0, 5.0]) == sch.factor([-10.0], [5.0]) > 0.0
    # pass hold: a car less than H behind is still being passed (f_i = 1), even while it drops back
    held = replace(sch, pass_hold_gap_m=6.0)
    assert sch.factor([-3.0], [-8.0]) == 0.0 and held.factor([-3.0], [-8.0]) == 1.0
    assert held.factor([-7.0], [-8.0]) == 0.0 and held.factor([-7.0], [5.0]) == sch.factor([-7.0], [5.0])  # beyond H: behind
    assert held.factor([12.0], [0.0]) == sch.factor([12.0], [0.0])  # ahead: unchanged
    assert replace(floor, pass_hold_gap_m=6.0).speed_scale(0.9, 100.0, 40.0, [97.0], [45.0], 5000.0) == 0.9  # beside, not behind


def test_schedule_weight_wraps_the_gap_over_the_finish_line():
    sch = load_schedule()
    # ego just past the line, opponent just before it: 5 m behind, not 4995 m ahead
    assert sch.weight(10.0, 2.0, 50.0, [4997.0], [55.0], 5000.0) == pytest.approx(10.0 * (1 - 5 / sch.behind_range_m))


# -- runner: equality with run_episodes, determinism, cache ---------------------------------------------------


def test_baseline_config_equals_run_episodes_and_is_deterministic(tiny_set, tmp_path):
    spec = EvalSpec("w0", baseline_planner=True)
    a = run_config("t", spec, tiny_set, EvalContext(), seed=3, workers=2, cache_dir=tmp_path / "a", progress=False)
    b = run_config("t", spec, tiny_set, EvalContext(), seed=3, workers=1, cache_dir=tmp_path / "b", progress=False)
    reference = run_episodes(tiny_set, BaselinePolicyFactory(), None, workers=1, seed=3)
    for ea, eb, r in zip(a["episodes"], b["episodes"], reference):
        assert ea["metrics"] == eb["metrics"]
        assert tuple(ea["metrics"]["progress_m"]) == r.metrics.progress_m and ea["seed"] == r.seed
        assert len(ea["plan_ms"]) == 20  # 2 s at 10 Hz, timed


def test_a_logged_guided_episode_holds_the_guidance_of_every_ego_plan(tiny_set):
    from hybrid_planner_ros.eval.runner import run_episode_job

    spec = EvalSpec("sched", 10.0, guidance="fixed", schedule=load_schedule())
    entry = run_episode_job((0, tiny_set[0], 5, spec, EvalContext(record_log=True)))
    guidance = entry["log"]["ego_guidance"]
    n = len(entry["plan_ms"])  # 2 s at 10 Hz
    assert n == 20 and all(len(guidance[key]) == n for key in ("t_s", "p_vel", "irp_shift_m", "w_strat"))
    np.testing.assert_allclose(guidance["t_s"], 0.1 * np.arange(n), atol=1e-9)
    assert all(p > 0.0 for p in guidance["p_vel"]) and all(0.0 <= w <= 10.0 for w in guidance["w_strat"])
    assert "ego_guidance" not in (run_episode_job((0, tiny_set[0], 5, EvalSpec("w0"), EvalContext(record_log=True)))["log"])


def test_the_evaluation_counts_the_egos_evasive_plans_and_a_row_sums_them_where_recorded(tiny_set):
    """TimedPlanner counts the plans taken from the evasive pool (a car met too soon: one; a free road: none),
    each entry holds its count, and a row sums them, or says None for a cache from before the count."""
    from hybrid_planner_ros.eval.recording import TimedPlanner
    from hybrid_planner_ros.eval.runner import run_episode_job
    from hybrid_planner_ros.eval.studies import set_summary
    from hybrid_planner_ros.planning import FrenetState, Predictions, SamplingPlanner, load_planner_config
    from hybrid_planner_ros.sim.runner import cached_reference, cached_vehicle

    ref = cached_reference("YasMarina")
    timed = TimedPlanner(SamplingPlanner.create(ref, cached_vehicle(), load_planner_config()))
    assert timed.config.evasive_lateral_s > 0.0  # the shipped ego's
    s0 = 1700.0
    t = np.arange(1, 31) * 0.1
    slow = Predictions(t, (s0 + 25.0 + 20.0 * t)[None, :], np.zeros((1, t.size)))
    state = FrenetState(s0, 50.0, 0.0, 0.0, 0.0, 0.0)
    assert timed.plan(state, slow).evasive and not timed.plan(state, None).evasive and timed.evasive_plans == 1
    spec = EvalSpec("w0")
    entries = [run_episode_job((i, tiny_set[i], 5, spec, EvalContext())) for i in range(2)]
    assert all(e["evasive_plans"] >= 0 for e in entries)
    row = set_summary({"episodes": entries}, spec, 100, 0)
    assert row["evasive_plans_ego"] == sum(e["evasive_plans"] for e in entries)
    old = [{k: v for k, v in e.items() if k != "evasive_plans"} for e in entries]
    assert set_summary({"episodes": old}, spec, 100, 0)["evasive_plans_ego"] is None


def test_guided_config_is_deterministic_and_records_timing(tiny_set, tmp_path):
    spec = EvalSpec("sched", 10.0, guidance="fixed", schedule=load_schedule())
    runs = [run_config("t", spec, tiny_set, EvalContext(), seed=0, workers=1, cache_dir=tmp_path / str(k), progress=False) for k in range(2)]
    assert [e["metrics"] for e in runs[0]["episodes"]] == [e["metrics"] for e in runs[1]["episodes"]]
    entry = runs[0]["episodes"][0]
    assert len(entry["irp_ms"]) == len(entry["plan_ms"]) == 20 and 0.0 <= entry["mean_w_strat"] <= 10.0
    assert all(len(e["contacts"]) == e["metrics"]["ego_collision_events"] for e in runs[0]["episodes"])


def test_second_call_skips_a_cached_config_and_a_partial_one_resumes(tiny_set, tmp_path, monkeypatch):
    import hybrid_planner_ros.eval.runner as runner

    spec = EvalSpec("w0")
    first = run_config("t", spec, tiny_set, EvalContext(), seed=0, workers=1, cache_dir=tmp_path, progress=False)
    assert not first["cached"] and first["complete"]
    calls = []
    original = runner.run_episode_job
    monkeypatch.setattr(runner, "run_episode_job", lambda job: calls.append(job[0]) or original(job))
    second = run_config("t", spec, tiny_set, EvalContext(), seed=0, workers=1, cache_dir=tmp_path, progress=False)
    assert second["cached"] and calls == [] and second["episodes"] == first["episodes"]
    # another seed is another key: rerun
    run_config("t", spec, tiny_set, EvalContext(), seed=1, workers=1, cache_dir=tmp_path, progress=False)
    assert calls == [0, 1]
    # a partial file with the right key resumes with the missing episode only
    path = tmp_path / "t" / "w0.json"
    doc = json.loads(path.read_text())
    doc["episodes"], doc["complete"] = doc["episodes"][:1], False
    path.write_text(json.dumps(doc))
    calls.clear()
    third = run_config("t", spec, tiny_set, EvalContext(), seed=1, workers=1, cache_dir=tmp_path, progress=False)
    assert calls == [1] and third["complete"] and len(third["episodes"]) == 2


def test_cache_key_covers_spec_seed_scenarios_and_guidance(tiny_set):
    ctx = EvalContext()
    key = cache_key(EvalSpec("a", 1.0, "fixed"), ctx, tiny_set, 0)[0]
    assert key == cache_key(EvalSpec("a", 1.0, "fixed"), ctx, tiny_set, 0)[0]
    assert key != cache_key(EvalSpec("a", 2.0, "fixed"), ctx, tiny_set, 0)[0]
    assert key != cache_key(EvalSpec("a", 1.0, "fixed"), ctx, tiny_set, 1)[0]
    assert key != cache_key(EvalSpec("a", 1.0, "fixed"), ctx, tiny_set[:1], 0)[0]
    assert key != cache_key(EvalSpec("a", 1.0, "fixed"), replace(ctx, fixed_theta=(1.0, 0.5, 0.1, 0.2)), tiny_set, 0)[0]


def test_the_path_only_extra_is_the_default_without_its_speed_part(tiny_set):
    """schedule_path_only (the fifth study's candidate) is the schedule row with the baseline's p_vel: the same
    weight, schedule and guidance, strategy_speed off, and so a key of its own."""
    from hybrid_planner_ros.eval.studies import StudyOptions, ablation_specs

    specs = {s.name: s for s in ablation_specs(StudyOptions(guidance="fixed", w_default=10.0))}
    default, path_only = specs["schedule"], specs["schedule_path_only"]
    assert path_only.extra and not path_only.strategy_speed and default.strategy_speed
    assert replace(path_only, name=default.name, strategy_speed=True, label=default.label, extra=False) == default
    ctx = EvalContext()
    assert cache_key(path_only, ctx, tiny_set, 0)[0] != cache_key(default, ctx, tiny_set, 0)[0]
    assert "schedule_path_only" not in {s.name for s in ablation_specs(StudyOptions(guidance="fixed", w_default=10.0, extras=False))}


def test_the_baseline_row_drives_the_opponents_planner_and_the_key_holds_what_each_car_drives(tiny_set, tmp_path):
    from hybrid_planner_ros.eval.runner import ego_planner_config, opponents_planner_config
    from hybrid_planner_ros.eval.studies import StudyOptions, ablation_specs, study_specs
    from hybrid_planner_ros.planning.config import load_planner_config

    ctx = EvalContext()
    own, opponents = load_planner_config(), opponents_planner_config(ctx)
    assert own.collision_horizon_s > 0.0 and opponents.collision_horizon_s == 0.0
    baseline, hybrid = study_specs(StudyOptions(guidance="fixed", w_default=10.0))
    assert baseline.baseline_planner and not hybrid.baseline_planner
    assert ego_planner_config(baseline, ctx) == opponents and ego_planner_config(hybrid, ctx) == own
    extra = {s.name: s for s in ablation_specs(StudyOptions(guidance="fixed", w_default=10.0))}["w0_own_planner"]
    assert ego_planner_config(extra, ctx) == own
    base_key, base_settings = cache_key(baseline, ctx, tiny_set, 0)
    own_key, own_settings = cache_key(replace(baseline, baseline_planner=False), ctx, tiny_set, 0)
    assert base_settings["planner_config"] == own_settings["planner_config"] == keyed_planner_settings(opponents)
    assert "ego_planner_config" not in base_settings and own_settings["ego_planner_config"] == keyed_planner_settings(own)
    assert base_key != own_key
    # a setting added after the studies' caches is left out of the key at its neutral value, and only then
    assert not own.collision_prediction_fallback and "collision_prediction_fallback" not in own_settings["ego_planner_config"]
    neutral_in_own = {k for k, v in KEY_NEUTRAL_PLANNER_SETTINGS.items() if getattr(own, k) == v}
    assert set(asdict(own)) - set(own_settings["ego_planner_config"]) == neutral_in_own
    # the shipped ego's evasive pool is in its key; the opponents', at 0, is not (their cached rows keep their keys)
    assert own_settings["ego_planner_config"]["evasive_lateral_s"] == own.evasive_lateral_s > 0.0
    assert opponents.evasive_lateral_s == 0.0 and "evasive_lateral_s" not in base_settings["planner_config"]
    fallback_file = tmp_path / "fallback.yaml"
    fallback_file.write_text("sampling_planner:\n  ros__parameters:\n    planner:\n      collision_prediction_fallback: true\n")
    fallback_key, fallback_settings = cache_key(
        replace(baseline, baseline_planner=False), replace(ctx, ego_planner_config_path=str(fallback_file)), tiny_set, 0
    )
    assert fallback_settings["ego_planner_config"]["collision_prediction_fallback"] is True and fallback_key != own_key
    # opponents that drive the ego's planner and predict as it does: the flag changes nothing, so neither does the key
    same = replace(ctx, sim_config=replace(ctx.sim_config, opponent_planner=(), opponents_prediction=None))
    assert cache_key(baseline, same, tiny_set, 0) == cache_key(replace(baseline, baseline_planner=False), same, tiny_set, 0)


# -- the command and its result file ----------------------------------------------------------------------------


def test_cli_all_writes_the_result_schema_and_skips_on_the_second_call(tmp_path, capsys):
    from hybrid_planner_ros.tools.eval_cli import main

    args = [
        "all",
        "--episodes",
        "2",
        "--duration",
        "2",
        "--guidance",
        "fixed",
        "--bootstrap",
        "200",
        "--quiet",
        "--cache",
        str(tmp_path / "cache"),
        "--out",
        str(tmp_path / "out"),
    ]
    assert main(args) == 0
    out = tmp_path / "out"
    for name in (
        "results.json",
        "ablation.md",
        "random.md",
        "scenarios.md",
        "runtime.md",
        "cost_scales.md",
        "scenario_T1.png",
        "scenario_T5.png",
        "runtime.png",
        "ablation.png",
        "contacts.md",
        "contacts.png",
    ):
        assert (out / name).is_file(), name
    doc = json.loads((out / "results.json").read_text())
    assert doc["episodes"] == 2 and doc["seed"] == 0 and "hybrid-eval all" in doc["commands"]["ablation"]
    assert [r["w_strat"] for r in doc["ablation"]] == [0.0, 1e2, 1e4, 1e6, 1e8]
    for row in doc["ablation"] + [doc["schedule"]]:
        assert set(row) >= {"w_strat", "collisions", "avg_delta_p", "collisions_ci95", "avg_delta_p_ci95"}
        assert row["collisions_ci95"][0] <= row["collisions"] <= row["collisions_ci95"][1]
    assert doc["schedule"]["w_strat"] is None and "schedule" in doc["schedule"]
    # the weights of our cost scale run with `all`; the extra rows only with --extras
    assert [r["config"] for r in doc["extra_rows"]] == ["w1", "w10"] and doc["w_default"] == 10.0
    assert doc["schedule"]["schedule"]["w_max"] == 10.0
    assert "vs_baseline" not in doc["ablation"][0] and {"collisions_diff", "avg_delta_p_diff_ci95"} <= set(doc["ablation"][1]["vs_baseline"])
    assert "Against the baseline on the same episodes" in (out / "ablation.md").read_text()
    for scen in ("T1", "T5"):
        assert set(doc["scenarios"][scen]) == {"baseline", "hybrid", "hybrid_irp_only", "hybrid_schedule"}
        assert {"position_kept", "collision"} <= set(doc["scenarios"][scen]["hybrid"])
    assert "plan_ms" in doc["runtime"]["w0"] and "cycle_ms" in doc["runtime"]["w1e4"]
    assert doc["bootstrap"] == {"resamples": 200, "level": 0.95, "seed": 0}
    assert "Produced by `hybrid-eval all" in (out / "ablation.md").read_text()
    assert set(doc["contacts"]) >= {"w0", "w1e4", "schedule"} and "hybrid-eval all" in doc["commands"]["contacts"]
    assert all(t["episodes"] == 2 and t["contacts"] == t["at_fault"] + t["not_at_fault"] for t in doc["contacts"].values())
    capsys.readouterr()
    assert main(args) == 0
    assert json.loads(capsys.readouterr().out)["wall_time_s"] < 15.0  # everything cached: only the report is rebuilt
    only = ["random", "--only", "w0"] + args[1:]
    assert main(only) == 0  # --only runs the named configurations and writes no report
    assert json.loads(capsys.readouterr().out) == {"ran": ["w0"]}
    (cache_file,) = (tmp_path / "cache").glob("*-random-*/w1e8.json")
    cache_file.unlink()  # as if that configuration had not finished yet
    assert main(["ablation", "--cached"] + args[1:]) == 0  # reports what is complete, runs nothing
    doc = json.loads((out / "results.json").read_text())
    assert doc["not_run"] == ["w1e8"] and [r["w_strat"] for r in doc["ablation"]] == [0.0, 1e2, 1e4, 1e6]
    assert "Not run yet" in (out / "ablation.md").read_text() and not cache_file.exists()


def test_cli_rejects_a_missing_model(tmp_path):
    from hybrid_planner_ros.tools.eval_cli import main

    assert main(["random", "--model", str(tmp_path / "none.pt"), "--out", str(tmp_path)]) == 2


def _entry(index: int, collided: bool, delta_p: int) -> dict:
    metrics = {
        "ego_index": 0,
        "ego_collision_events": int(collided),
        "ego_collided": collided,
        "collision_events": [int(collided)] * 3,
        "delta_position": delta_p,
        "start_rank": 1,
        "end_rank": 1 - delta_p,
        "progress_m": [100.0] * 3,
        "min_centre_distance_m": 5.0,
        "min_clearance_m": None,
        "max_penetration_m": 0.0,
        "offtrack_events": [0] * 3,
        "planner_fallbacks": [0] * 3,
        "duration_s": 1.0,
        "steps": 20,
    }
    return {"index": index, "seed": 100 + index, "metrics": metrics}


def test_paired_difference_to_the_baseline_cancels_what_the_episodes_share():
    from hybrid_planner_ros.eval.studies import paired_difference

    base = {"episodes": [_entry(k, k % 3 == 0, (k % 3) - 1) for k in range(30)]}
    assert paired_difference(base, base, 500, 0) == {
        "collisions_diff": 0,
        "collisions_diff_ci95": [0.0, 0.0],
        "avg_delta_p_diff": 0.0,
        "avg_delta_p_diff_ci95": [0.0, 0.0],
    }
    # every episode one position better and the 10 collisions gone: both differences are certain
    better = {"episodes": [_entry(k, False, (k % 3) - 1 + 1) for k in range(30)]}
    diff = paired_difference(better, base, 500, 0)
    assert diff["collisions_diff"] == -10 and diff["collisions_diff_ci95"][1] < 0
    assert diff["avg_delta_p_diff"] == 1.0 and diff["avg_delta_p_diff_ci95"] == [1.0, 1.0]
    other = {"episodes": [dict(e, seed=e["seed"] + 1) for e in better["episodes"]]}
    assert paired_difference(other, base, 500, 0) is None  # not the same episodes: no paired comparison


def test_study_decision_follows_the_pre_registered_rule():
    from hybrid_planner_ros.eval.studies import study_decision

    base = {"episodes": [_entry(k, k % 3 == 0, 0) for k in range(30)]}  # 10 collisions
    better = {"episodes": [_entry(k, False, 1) for k in range(30)]}
    # 5 episodes at fault; 4 collisions decided at the start (their first contact, at 1 s, before a later one)
    base_contacts = [
        {"episode": k, "at_fault": k % 6 == 0, "t_s": 1.0 if k < 12 else 9.0, "phase": "start" if k < 12 else "race"} for k in range(0, 30, 3)
    ]
    base_contacts.append({"episode": 0, "at_fault": False, "t_s": 7.0, "phase": "race"})
    decision = study_decision(base, better, base_contacts, [], 500, 0)
    assert decision["fewer_collisions"] and decision["higher_avg_delta_p"] and decision["fewer_at_fault_collisions"]
    assert decision["collisions_change_pct"] == -100.0
    assert decision["at_fault_collisions"] == {"baseline": 5, "default": 0, "diff": -5, "diff_ci95": decision["at_fault_collisions"]["diff_ci95"]}
    assert decision["start_collisions"] == {"baseline": 4, "default": 0, "both": 0}
    race = decision["race_collisions"]
    assert (race["baseline"], race["default"], race["diff"]) == (6, 0, -6) and race["diff_ci95"][1] < 0
    same = study_decision(base, base, base_contacts, base_contacts, 500, 0)
    assert not (same["fewer_collisions"] or same["higher_avg_delta_p"] or same["fewer_at_fault_collisions"])
    assert same["start_collisions"] == {"baseline": 4, "default": 4, "both": 4} and same["race_collisions"]["diff_ci95"] == [0.0, 0.0]
    with pytest.raises(ValueError, match="same episodes"):
        study_decision(base, {"episodes": [dict(e, seed=0) for e in better["episodes"]]}, [], [], 500, 0)


def test_cli_study_runs_the_two_rows_and_writes_the_decision(tmp_path):
    from hybrid_planner_ros.tools.eval_cli import main

    args = [
        "study",
        "--episodes",
        "2",
        "--duration",
        "2",
        "--guidance",
        "fixed",
        "--bootstrap",
        "200",
        "--quiet",
        "--cache",
        str(tmp_path / "cache"),
        "--out",
        str(tmp_path / "out"),
    ]
    assert main(args) == 0
    study = tmp_path / "out" / "study"
    for name in ("study.md", "results.json", "contacts.md", "contacts.png"):
        assert (study / name).is_file(), name
    doc = json.loads((study / "results.json").read_text())
    assert list(doc["study"]["rows"]) == ["w0", "schedule"] and doc["episodes"] == 2
    assert {"fewer_collisions", "higher_avg_delta_p", "at_fault_collisions"} <= set(doc["study"]["decision"])
    assert "hybrid-eval study" in (study / "study.md").read_text()
    assert sorted(p.name for p in (tmp_path / "cache").glob("*/*.json")) == ["schedule.json", "w0.json"]
    # the rows' episodes are archived beside the report, and compare as the cache's rows do
    from hybrid_planner_ros.eval.archive import TIMING_SERIES, read_row
    from hybrid_planner_ros.eval.studies import paired_difference, row_figures

    cached = {p.stem: json.loads(p.read_text()) for p in (tmp_path / "cache").glob("*/*.json")}
    archived = {name: read_row(study / "rows" / f"{name}.json.gz") for name in ("w0", "schedule")}
    for name, doc in archived.items():
        assert doc["key"] == cached[name]["key"] and row_figures(doc) == row_figures(cached[name])
        assert not any(series in e for e in doc["episodes"] for series in TIMING_SERIES)
        assert all("plan_ms" in e for e in cached[name]["episodes"])  # what the archive leaves out is there to leave
    assert paired_difference(archived["schedule"], archived["w0"], 200, 0) == paired_difference(cached["schedule"], cached["w0"], 200, 0)


def test_a_row_archive_is_the_same_bytes_twice_and_refuses_what_is_not_a_complete_row(tmp_path):
    from hybrid_planner_ros.eval.archive import RowFileError, read_row, write_row_archive

    row = {"key": "k", "settings": {"seed": 0}, "complete": True, "episodes": [_entry(k, k == 1, k - 1) | {"plan_ms": [1.0]} for k in range(3)]}
    first, second = write_row_archive(row, tmp_path / "a" / "r.json.gz"), write_row_archive(row, tmp_path / "b" / "r.json.gz")
    assert first.read_bytes() == second.read_bytes()
    back = read_row(first)
    assert back["complete"] and back["archived"] and [e["seed"] for e in back["episodes"]] == [e["seed"] for e in row["episodes"]]
    assert "plan_ms" not in back["episodes"][0] and back["episodes"][1]["metrics"] == row["episodes"][1]["metrics"]
    with pytest.raises(RowFileError, match="complete"):
        write_row_archive(dict(row, complete=False), tmp_path / "c.json.gz")
    with pytest.raises(RowFileError, match=r"\.json\.gz"):
        write_row_archive(row, tmp_path / "c.json")
    with pytest.raises(RowFileError, match="no such row file"):
        read_row(tmp_path / "missing.json.gz")
    (tmp_path / "bad.json.gz").write_bytes(b"not gzip")
    with pytest.raises(RowFileError, match="not a row file"):
        read_row(tmp_path / "bad.json.gz")


def test_a_set_larger_than_the_configured_one_is_a_new_draw_of_that_size():
    from hybrid_planner_ros.eval.studies import StudyOptions, scenario_set

    ref, vehicle = cached_reference("YasMarina"), cached_vehicle()
    small = scenario_set(ref, vehicle, "random", StudyOptions("game", 10.0, episodes=3))
    assert [s.name for s in small] == [s.name for s in randomized_scenarios(ref, vehicle)[:3]]
    large = scenario_set(ref, vehicle, "random", StudyOptions("game", 10.0, episodes=250))
    assert len(large) == 250 and len({s.name for s in large}) == 250


def test_only_with_a_name_the_command_does_not_have_is_refused(tmp_path, capsys):
    from hybrid_planner_ros.tools.eval_cli import main

    code = main(
        [
            "random",
            "--only",
            "w0,schedul",
            "--episodes",
            "2",
            "--duration",
            "1",
            "--cache",
            str(tmp_path / "c"),
            "--out",
            str(tmp_path / "o"),
            "--quiet",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and "no configuration named schedul" in err and "w0" in err
    assert not (tmp_path / "c").exists()  # nothing ran


def test_only_with_a_name_no_configuration_has_is_an_error_listing_the_known_ones(tmp_path, capsys):
    from hybrid_planner_ros.tools.eval_cli import main

    args = [
        "random",
        "--only",
        "w0,w1",
        "--episodes",
        "2",
        "--duration",
        "2",
        "--guidance",
        "fixed",
        "--quiet",
        "--cache",
        str(tmp_path / "cache"),
        "--out",
        str(tmp_path / "out"),
    ]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "--only: no configuration named w1" in err and "w0" in err and "hybrid" in err
    assert not (tmp_path / "cache").exists()  # nothing ran


def test_the_braking_prediction_is_left_out_of_the_key_only_when_off(tiny_set):
    """brake_hold_s came after the studies' caches: at 0 the key is the one before it, set it changes the key."""
    from hybrid_planner_ros.eval.runner import KEY_NEUTRAL_PREDICTION_SETTINGS
    from hybrid_planner_ros.sim.config import as_published_planner

    shipped = EvalContext()
    off = replace(shipped, sim_config=as_published_planner(shipped.sim_config))  # every car without it
    spec = EvalSpec("w0")
    key, settings = cache_key(spec, off, tiny_set, 0)
    assert off.sim_config.prediction.brake_hold_s == KEY_NEUTRAL_PREDICTION_SETTINGS["brake_hold_s"]
    assert "brake_hold_s" not in settings["sim_config"]["prediction"] and settings["sim_config"]["opponents_prediction"] is None
    braking_key, braking_settings = cache_key(spec, shipped, tiny_set, 0)
    assert braking_settings["sim_config"]["prediction"]["brake_hold_s"] == 2.0 and braking_key != key
    assert "brake_hold_s" not in braking_settings["sim_config"]["opponents_prediction"]


def test_the_baseline_row_predicts_as_the_opponents_and_keeps_its_key(tiny_set):
    """The studies' baseline row drives the published planner: it plans against the opponents' prediction,
    without the ego's braking part, and so its key is the one of the baseline rows run before that part was
    shipped (the archived rows stay valid)."""
    from hybrid_planner_ros.eval.runner import episode_sim_config
    from hybrid_planner_ros.sim.config import as_published_planner

    shipped = EvalContext()
    baseline, hybrid = EvalSpec("w0", baseline_planner=True), EvalSpec("w10", 10.0, "game")
    assert episode_sim_config(baseline, shipped).prediction == shipped.sim_config.opponents_prediction
    assert episode_sim_config(baseline, shipped).prediction.brake_hold_s == 0.0
    assert episode_sim_config(hybrid, shipped) == shipped.sim_config and shipped.sim_config.prediction.brake_hold_s == 2.0
    before = replace(shipped, sim_config=as_published_planner(shipped.sim_config))  # every car as before
    assert cache_key(baseline, shipped, tiny_set, 0) == cache_key(baseline, before, tiny_set, 0)
