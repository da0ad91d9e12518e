"""Training pipeline of the game module: IRP providers, the episode->theta chain, data generation (shards,
resume, determinism), `hybrid-train value/potential` end to end on a tiny dataset, and the CLI's errors."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from hybrid_planner_ros.game import THETA_HIGH, THETA_LOW, GameDataset, GameModel, Normaliser, Theta, clip_bounds, load_irp_config
from hybrid_planner_ros.studies.datagen import (
    PROGRESS_LOG,
    DatagenSettings,
    deviating_agent,
    generate,
    load_dataset,
    shard_is_valid,
    shard_path,
    theta_chain,
)
from hybrid_planner_ros.game.features import FeatureLayout
from hybrid_planner_ros.game.providers import FixedThetaIRP, GameIRP, observation_agents
from hybrid_planner_ros.game.synthetic import synthetic_dataset
from hybrid_planner_ros.tools import train_cli

TINY = dict(episodes=4, duration_s=6.5, warmup_s=1.0, sample_period_s=0.5, shard_size=2, seed=3)


# -- theta chain ----------------------------------------------------------------------------------------------


def test_theta_chain_is_deterministic_prefix_stable_and_unilateral():
    chain = theta_chain(200, seed=7)
    assert chain.shape == (200, 3, 4)
    np.testing.assert_array_equal(chain, theta_chain(200, seed=7))
    np.testing.assert_array_equal(chain[:37], theta_chain(37, seed=7))  # episode k depends on (seed, k) only
    assert not np.array_equal(chain, theta_chain(200, seed=8))
    assert np.all(chain >= THETA_LOW) and np.all(chain <= THETA_HIGH)
    changed = np.any(chain[1:] != chain[:-1], axis=2)  # (199, 3): which agents changed per episode
    np.testing.assert_array_equal(changed.sum(axis=1), np.ones(199))  # exactly one agent per episode
    dev = deviating_agent(chain)
    assert dev[0] == -1 and set(dev[1:].tolist()) == {0, 1, 2}
    np.testing.assert_array_equal(dev[1:], np.argmax(changed, axis=1))


def test_settings_validation():
    with pytest.raises(ValueError, match="warmup_s \\+ horizon_s"):
        DatagenSettings(duration_s=4.0)
    with pytest.raises(ValueError, match="episodes"):
        DatagenSettings(episodes=0)
    s = DatagenSettings(episodes=120, shard_size=50, duration_s=15.0, warmup_s=1.0, sample_period_s=0.5)
    assert s.n_shards == 3 and list(s.shard_episodes(2)) == list(range(100, 120))
    np.testing.assert_allclose(s.sample_times_s(), 1.0 + 0.5 * np.arange(19))


# -- providers --------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def observation():
    from hybrid_planner_ros.sim import (
        ConstantSpeedPolicy,
        RandomSettings,
        SimConfig,
        Simulator,
        cached_reference,
        cached_vehicle,
        randomized_scenarios,
    )

    ref, vehicle = cached_reference("YasMarina"), cached_vehicle()
    scenario = randomized_scenarios(ref, vehicle, RandomSettings(n_episodes=1, seed=11, spacing_min_m=15.0, spacing_max_m=20.0))[0]
    sim = Simulator(ref, vehicle, scenario, [ConstantSpeedPolicy(ref)] * 3, SimConfig())
    return ref, sim.observation()


def _inside_bounds(ref, irp, margin=load_irp_config().clip_margin_m):
    low, high = clip_bounds(ref, irp.s_m, margin)
    return np.all(irp.d_m >= low - 1e-9) and np.all(irp.d_m <= high + 1e-9)


def test_fixed_theta_irp_inside_bounds_and_picklable(observation):
    ref, obs = observation
    theta = Theta(0.9, 1.2, 0.01, 1.0)  # widest shift: saturates at the clip bounds
    provider = FixedThetaIRP(ref, theta)
    shifted = 0
    for agent in range(3):
        irp, p_vel = provider(agent, obs.time_s, obs)
        assert p_vel == pytest.approx(0.9)
        assert irp.s_m[0] == pytest.approx(obs.s_m[agent])
        assert _inside_bounds(ref, irp)
        shifted += int(np.any(np.abs(irp.d_m) > 1e-6))
    assert shifted >= 1  # cars 15-20 m apart: at least one overtake or block is active
    clone = pickle.loads(pickle.dumps(provider))
    np.testing.assert_array_equal(clone(1, obs.time_s, obs)[0].d_m, provider(1, obs.time_s, obs)[0].d_m)
    agents = observation_agents(ref, obs)
    assert len(agents) == 3 and all(abs(a.heading_err_rad) < 0.5 for a in agents)
    with pytest.raises(ValueError, match="agent_index"):
        provider(3, obs.time_s, obs)


@pytest.fixture(scope="module")
def small_model(observation):
    data = synthetic_dataset(observation[0], n_rows=512, seed=0)
    norm = Normaliser.fit(data.features(), data.targets_m)
    return GameModel.create(FeatureLayout(), norm, seed=0)


def test_game_irp_solves_warm_starts_resets_and_pickles(observation, small_model, tmp_path):
    ref, obs = observation
    provider = GameIRP(small_model, ref)
    for agent in range(3):
        irp, p_vel = provider(agent, obs.time_s, obs)
        assert THETA_LOW[0] <= p_vel <= THETA_HIGH[0]
        assert _inside_bounds(ref, irp)
    assert provider.last_theta(0) is not None
    stats = provider.stats()
    assert stats["calls"] == 3 and stats["median_ms"] > 0.0 and 0 <= stats["mean_iterations"] <= 20
    provider(0, obs.time_s, obs)  # time did not increase: a new episode, the warm start is dropped first
    assert provider.stats()["calls"] == 4
    provider.reset()
    assert provider.last_theta(0) is None and provider.stats()["calls"] == 4
    path = small_model.save(tmp_path / "m.pt")
    lazy = GameIRP(path, ref)
    blob = pickle.dumps(lazy)
    assert len(blob) < 200_000  # the model is not pickled along, only its path
    clone = pickle.loads(blob)
    irp_a, p_a = clone(0, obs.time_s, obs)
    irp_b, p_b = GameIRP(small_model, ref)(0, obs.time_s, obs)
    assert p_a == pytest.approx(p_b, abs=1e-6)
    np.testing.assert_allclose(irp_a.d_m, irp_b.d_m, atol=1e-6)
    assert pickle.loads(pickle.dumps(provider)).stats()["calls"] == 4
    with pytest.raises(ValueError, match="GameModel"):
        GameIRP(42, ref)


def test_game_irp_drives_the_ego_through_run_episodes(small_model, tmp_path):
    from hybrid_planner_ros.sim import (
        BaselinePolicyFactory,
        RandomSettings,
        SimConfig,
        cached_reference,
        cached_vehicle,
        randomized_scenarios,
        run_episodes,
    )

    ref = cached_reference("YasMarina")
    scenarios = randomized_scenarios(ref, cached_vehicle(), RandomSettings(n_episodes=2, duration_s=1.0, seed=5))
    provider = GameIRP(small_model.save(tmp_path / "m.pt"), ref)
    factory = BaselinePolicyFactory(ego_w_strat=1.0, ego_irp_provider=provider)
    two = run_episodes(scenarios, factory, SimConfig(), workers=2, seed=0)  # the provider crosses processes
    one = run_episodes(scenarios, factory, SimConfig(), workers=1, seed=0)
    assert [r.metrics.progress_m for r in two] == [r.metrics.progress_m for r in one]
    assert provider.stats()["calls"] == 2 * 10  # workers=1 ran here: 10 replans per 1 s episode


# -- data generation and training -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("game_data") / "data"
    settings = DatagenSettings(**TINY)
    manifest = generate(settings, out, workers=2, progress=False)
    return settings, out, manifest


def test_generate_writes_valid_shards_and_manifest(tiny_dataset):
    settings, out, manifest = tiny_dataset
    assert manifest["status"] == "complete" and manifest["n_shards"] == 2
    assert json.loads((out / "manifest.json").read_text())["settings"] == settings.to_dict()
    data = load_dataset(out)
    per_episode = settings.sample_times_s().size
    assert len(data) == manifest["rows"] == 4 * per_episode
    assert sorted(set(data.rows["episode"].tolist())) == [0, 1, 2, 3]
    chain = theta_chain(settings.episodes, settings.seed)
    for e in range(4):
        np.testing.assert_array_equal(data.rows["theta"][data.rows["episode"] == e], np.broadcast_to(chain[e], (per_episode, 3, 4)))
    progress = data.targets_m
    assert np.all(progress > -1.0) and np.all(progress < 95.0 * settings.horizon_s)  # forward, below v_max * H
    assert np.all(data.rows["v_mps"] >= 0.0)
    assert all(shard_is_valid(shard_path(out, k), settings, k) for k in range(2))


def test_resume_skips_valid_shards_and_regenerates_identically(tiny_dataset):
    settings, out, _ = tiny_dataset
    before = {k: GameDataset.load(shard_path(out, k)).rows for k in range(2)}
    mtime0 = shard_path(out, 0).stat().st_mtime_ns
    shard_path(out, 1).unlink()
    shard_path(out, 1).with_name("shard_0001.npz").write_bytes(b"truncated")  # an invalid shard is redone
    manifest = generate(settings, out, workers=1, progress=False)
    assert manifest["runs"][-1]["episodes_run"] == 2  # only shard 1 (episodes 2, 3) ran again
    assert shard_path(out, 0).stat().st_mtime_ns == mtime0
    starts = [line for line in (out / PROGRESS_LOG).read_text().splitlines() if " start: " in line]
    assert "1 shard(s) valid already" in starts[-1]
    after = GameDataset.load(shard_path(out, 1)).rows
    for key, value in before[1].items():
        np.testing.assert_array_equal(after[key], value)  # 1 worker now, 2 before: the same data
    again = generate(settings, out, workers=2, progress=False)
    assert again["runs"][-1]["episodes_run"] == 0


def test_resume_refuses_a_dataset_of_other_planner_or_sim_settings(tiny_dataset, tmp_path):
    settings, out, _ = tiny_dataset
    copy = tmp_path / "copy"
    copy.mkdir()
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["effective_configs"]["sim"]["dt_s"] = 0.1  # as if config/sim.yaml had changed since
    (copy / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match=r"other planner/simulator settings \(sim.dt_s differ\)"):
        generate(settings, copy, workers=1, progress=False)


def test_cli_value_and_potential_end_to_end(tiny_dataset, tmp_path, capsys):
    _, data_dir, _ = tiny_dataset
    out = tmp_path / "run"
    assert train_cli.main(["value", "--data", str(data_dir), "--out", str(out), "--iterations", "200", "--holdout", "0.25"]) == 0
    assert "paper 99.92 %" in capsys.readouterr().out
    value = json.loads((out / "value_summary.json").read_text())
    assert value["iterations"] == 200 and value["train_rows"] % 6 == 0 and np.isfinite(value["loss_reduction_pct"])
    assert (out / "value_loss.png").stat().st_size > 1000
    assert (
        train_cli.main(
            ["potential", "--data", str(data_dir), "--out", str(out), "--iterations", "100", "--holdout", "0.25", "--method", "finite_difference"]
        )
        == 0
    )
    assert "paper 99.82 %" in capsys.readouterr().out
    potential = json.loads((out / "potential_summary.json").read_text())
    assert potential["method"] == "finite_difference" and potential["alpha_m"]["max"] >= potential["alpha_m"]["mean"] >= 0.0
    model = GameModel.load(out / "game_model.pt")
    assert model.info["potential"]["iterations"] == 100 and model.info["value"]["iterations"] == 200
    assert (out / "game_model.pt").stat().st_size < 5_000_000
    release = tmp_path / "models"
    assert train_cli.main(["release", "--run", str(out), "--data", str(data_dir), "--out", str(release), "--command", "hybrid-train value ..."]) == 0
    card = (release / "MODEL_CARD.md").read_text()
    assert GameModel.load(release / "game_model.pt").info["potential"]["iterations"] == 100
    assert f"{potential['alpha_m']['max']:.2f} m" in card and "hybrid-train value ..." in card and "4 x" in card
    (out / "potential_summary.json").unlink()
    assert "potential file not found" in _error(capsys, ["release", "--run", str(out), "--data", str(data_dir), "--out", str(release)])


def test_a_model_of_two_tracks_is_trained_and_released_with_both_datasets(tiny_dataset, tmp_path, capsys):
    """--data A,B trains on both tracks' rows, and release checks both manifests and writes one card for them;
    a dataset of another design (here: other episode lengths) or other folders than the run's are refused."""
    settings, yas_dir, _ = tiny_dataset
    monza_dir = tmp_path / "monza"
    generate(DatagenSettings(**{**TINY, "seed": 4, "track": "Monza"}), monza_dir, workers=1, progress=False)
    data = f"{yas_dir},{monza_dir}"
    run = tmp_path / "run"
    assert train_cli.main(["value", "--data", data, "--out", str(run), "--iterations", "100", "--holdout", "0.25"]) == 0
    value = json.loads((run / "value_summary.json").read_text())
    per_episode = settings.sample_times_s().size
    assert value["rows"] == 8 * per_episode and value["episodes"] == 8  # both tracks' rows
    assert train_cli.main(["potential", "--data", data, "--out", str(run), "--iterations", "50", "--holdout", "0.25"]) == 0
    release = tmp_path / "models" / "multi"
    assert train_cli.main(["release", "--run", str(run), "--data", data, "--out", str(release)]) == 0
    card = (release / "MODEL_CARD.md").read_text()
    assert "| tracks | YasMarina, Monza |" in card and "| episodes | 8 x 6.5 s" in card and "Trained on 2 tracks" in card
    assert "seed 3, 4 |" in card
    summary = json.loads((release / "training_summary.json").read_text())
    assert summary["manifest"]["rows"] == 8 * per_episode and [m["settings"]["track"] for m in summary["manifests"]] == ["YasMarina", "Monza"]
    assert "was trained on" in _error(capsys, ["release", "--run", str(run), "--data", str(yas_dir), "--out", str(tmp_path / "x")])
    manifest = json.loads((monza_dir / "manifest.json").read_text())
    manifest["settings"]["duration_s"] = 8.0
    (monza_dir / "manifest.json").write_text(json.dumps(manifest))
    assert "not one design" in _error(capsys, ["release", "--run", str(run), "--data", data, "--out", str(tmp_path / "x")])


# -- CLI errors ---------------------------------------------------------------------------------------------------


def _error(capsys, argv) -> str:
    assert train_cli.main(argv) == 2
    return capsys.readouterr().err


def test_cli_errors(tiny_dataset, tmp_path, capsys):
    settings, data_dir, _ = tiny_dataset
    assert "dataset folder not found" in _error(capsys, ["value", "--data", str(tmp_path / "nope"), "--out", str(tmp_path)])
    (tmp_path / "empty").mkdir()
    assert "no shard_*.npz" in _error(capsys, ["value", "--data", str(tmp_path / "empty"), "--out", str(tmp_path)])
    assert "value model not found" in _error(capsys, ["potential", "--data", str(data_dir), "--out", str(tmp_path / "x")])
    assert "warmup_s + horizon_s" in _error(capsys, ["data", "--out", str(tmp_path / "d"), "--duration", "3"])
    assert "not a vendored track name" in _error(capsys, ["data", "--out", str(tmp_path / "d"), "--track", "Nowhere"])
    assert "other settings (seed differ)" in _error(
        capsys, ["data", "--out", str(data_dir), "--episodes", "4", "--duration", "6.5", "--shard-size", "2", "--seed", "4", "--quiet"]
    )
    try:
        import ray  # noqa: F401
    except ImportError:
        assert "needs the 'ray' package" in _error(
            capsys, ["data", "--out", str(tmp_path / "r"), "--episodes", "1", "--duration", "6", "--ray", "auto", "--quiet"]
        )
    assert "--holdout must be in (0, 1)" in _error(capsys, ["value", "--data", str(data_dir), "--out", str(tmp_path), "--holdout", "1.5"])
    with pytest.raises(SystemExit):
        train_cli.main(["value", "--iterations", "0"])
