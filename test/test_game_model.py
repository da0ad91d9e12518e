"""Features, dataset, networks, model files, training and the online ascent of hybrid_planner_ros.game."""

import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
import torch

from hybrid_planner_ros.game import (
    MODEL_VERSION,
    THETA_HIGH,
    THETA_LOW,
    AgentState,
    FeatureLayout,
    GameDataset,
    GameModel,
    Normaliser,
    Theta,
    block_diagonal_potential,
    estimate_alpha,
    joint_features,
    loss_reduction_pct,
    make_rows,
    load_ascent_config,
    numpy_potential,
    plot_loss,
    solve,
    synthetic_dataset,
    train_potential,
    train_value,
)
from hybrid_planner_ros.game.model import MODEL_FORMAT
from hybrid_planner_ros.game.potential import PotentialWeights, file_sha256, load_potential, snapshot_path
from hybrid_planner_ros.track import CACHE_ENV

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def data(yas):
    return synthetic_dataset(yas, 400, seed=3)


@pytest.fixture(scope="module")
def random_model(data):
    return GameModel.create(FeatureLayout(), Normaliser.fit(data.features(), data.targets_m), seed=7)


@pytest.fixture(scope="module")
def trained(data):
    train, held = data.split(0.2, seed=0)
    model, history = train_value(train, iterations=300, lr=1e-2, batch=64, seed=0)
    return model, history, train, held


def scenario():
    ego = AgentState(2000.0, 0.0, 45.0)
    return ego, [AgentState(1980.0, 2.0, 50.0), AgentState(2030.0, -1.5, 40.0)]


# -- features and dataset --------------------------------------------------------------------------------
def test_layout_and_features(yas):
    layout = FeatureLayout()
    assert layout.width == 30
    assert layout.names[:3] == ("gap_01", "gap_02", "gap_12")
    assert layout.names[layout.theta_columns(1)][0] == "theta_1_p_vel"
    thetas = np.array([Theta.middle().as_array(), THETA_LOW, THETA_HIGH])
    length = yas.length_m
    x = joint_features(yas, [length - 5.0, 10.0, 100.0], [0.5, -1.0, 2.0], [40.0, 41.0, 42.0], [0.01, 0.0, -0.02], thetas)
    assert x.shape == (1, 30)
    np.testing.assert_allclose(x[0, :3], [15.0, 105.0, 90.0])  # gaps wrapped over the line
    np.testing.assert_allclose(x[0, 3:12], [0.5, -1.0, 2.0, 40.0, 41.0, 42.0, 0.01, 0.0, -0.02])
    np.testing.assert_allclose(x[0, 12], yas.interp(yas.kappa_1pm, np.array(length - 5.0)))
    np.testing.assert_allclose(x[0, 15], yas.interp(yas.kappa_1pm, np.array(length + 45.0)))
    np.testing.assert_allclose(x[0, layout.theta_columns(2)], THETA_HIGH)


def test_the_game_steps_features_are_the_joint_features_bit_for_bit(yas):
    """state_features (the game step's path, no checks) against joint_features on random states, gaps over the line."""
    from hybrid_planner_ros.game.features import state_features

    rng = np.random.default_rng(4)
    for _ in range(200):
        s = rng.uniform(-50.0, yas.length_m + 50.0, 3)
        d, v, psi = rng.uniform(-5.0, 5.0, 3), rng.uniform(0.0, 90.0, 3), rng.uniform(-0.3, 0.3, 3)
        thetas = THETA_LOW + rng.uniform(0.0, 1.0, (3, 4)) * (THETA_HIGH - THETA_LOW)
        lookahead = float(rng.uniform(10.0, 100.0))
        expected = joint_features(yas, s, d, v, psi, thetas, FeatureLayout(lookahead_m=lookahead))[0]
        assert np.array_equal(state_features(yas, s, d, v, psi, thetas, lookahead), expected)


def test_make_rows_validates(yas):
    ok = dict(
        agents_s=[0.0, 1.0, 2.0],
        agents_d=[0.0] * 3,
        agents_v=[30.0] * 3,
        agents_heading_err=[0.0] * 3,
        thetas=np.tile(Theta.middle().as_array(), (3, 1)),
        progress_targets=[150.0] * 3,
    )
    rows = make_rows(yas, **ok)
    assert rows["s_m"].shape == (1, 3) and rows["theta"].shape == (1, 3, 4) and rows["episode"][0] == -1
    with pytest.raises(ValueError, match="agents_d"):
        make_rows(yas, **{**ok, "agents_d": [0.0, 0.0]})
    with pytest.raises(ValueError, match="Table I"):
        make_rows(yas, **{**ok, "thetas": np.full((3, 4), 2.0)})
    with pytest.raises(ValueError, match="finite"):
        make_rows(yas, **{**ok, "progress_targets": [np.nan, 0.0, 0.0]})


def test_dataset_save_load_concatenate_split(yas, data, tmp_path):
    path = data.save(tmp_path / "shard0")
    assert path.suffix == ".npz"
    loaded = GameDataset.load(path)
    assert (loaded.track, loaded.length_m, len(loaded)) == (data.track, data.length_m, len(data))
    for key, value in data.rows.items():
        np.testing.assert_array_equal(loaded.rows[key], value)
    both = GameDataset.load_many([path, path])
    assert len(both) == 2 * len(data)
    train, held = data.split(0.25, seed=1)
    assert len(train) + len(held) == len(data)
    assert not set(train.rows["episode"]) & set(held.rows["episode"])
    other = GameDataset(data.track, data.length_m + 1.0, data.lookahead_m, data.rows)
    with pytest.raises(ValueError, match="cannot concatenate"):
        GameDataset.concatenate([data, other])
    with pytest.raises(FileNotFoundError, match="nope.npz"):
        GameDataset.load(tmp_path / "nope.npz")
    bad = tmp_path / "bad.npz"
    np.savez(bad, format_version=np.array(99))
    with pytest.raises(ValueError, match="version 1 expected, got 99"):
        GameDataset.load(bad)


# -- networks and files ----------------------------------------------------------------------------------
def test_block_diagonal_warm_start_is_the_sum_of_values(random_model, data):
    z = torch.randn(64, 30)
    with torch.no_grad():
        total = sum(v(z)[:, 0] for v in random_model.values)
        torch.testing.assert_close(random_model.potential(z)[:, 0], total, rtol=1e-5, atol=1e-5)
    x = data.features()[:32]
    np.testing.assert_allclose(random_model.potential_m(x), random_model.value_m(x).sum(axis=1), rtol=1e-5, atol=1e-3)
    sizes = [tuple(p.shape) for p in random_model.potential.parameters()]
    assert sizes == [(384, 30), (384,), (384, 384), (384,), (192, 384), (192,), (1, 192), (1,)]
    # Off-diagonal blocks are zero: agent 0's hidden units never see agent 1's.
    w2 = random_model.potential[2].weight
    assert torch.count_nonzero(w2[:128, 128:]) == 0
    with pytest.raises(ValueError, match="3 value networks"):
        block_diagonal_potential(list(random_model.values)[:2])


def test_model_round_trip(random_model, data, tmp_path):
    path = random_model.save(tmp_path / "model.pt")
    loaded = GameModel.load(path)
    x = data.features()[:16]
    np.testing.assert_allclose(loaded.value_m(x), random_model.value_m(x))
    np.testing.assert_allclose(loaded.potential_m(x), random_model.potential_m(x))
    np.testing.assert_allclose(loaded.normaliser.feature_std, random_model.normaliser.feature_std)
    assert loaded.version == MODEL_VERSION and loaded.layout == random_model.layout


def _blob(model):
    return {
        "format": MODEL_FORMAT,
        "version": MODEL_VERSION,
        "meta": model.metadata(),
        "values": [v.state_dict() for v in model.values],
        "potential": model.potential.state_dict(),
    }


def test_model_file_errors(random_model, tmp_path):
    missing = tmp_path / "missing.pt"
    with pytest.raises(FileNotFoundError, match="missing.pt"):
        GameModel.load(missing)
    blob = _blob(random_model)
    blob["version"] = MODEL_VERSION + 1
    torch.save(blob, tmp_path / "v2.pt")
    with pytest.raises(ValueError, match=f"v2.pt: version {MODEL_VERSION} expected, got {MODEL_VERSION + 1}"):
        GameModel.load(tmp_path / "v2.pt")
    blob = _blob(random_model)
    blob["values"][0]["0.weight"] = torch.zeros(128, 31)
    torch.save(blob, tmp_path / "wide.pt")
    with pytest.raises(ValueError, match="input width 30 expected, got 31"):
        GameModel.load(tmp_path / "wide.pt")
    blob = _blob(random_model)
    blob["potential"]["2.weight"] = torch.zeros(384, 380)
    torch.save(blob, tmp_path / "shape.pt")
    with pytest.raises(ValueError, match=r"potential network tensor 2.weight has shape \(384, 380\)"):
        GameModel.load(tmp_path / "shape.pt")
    blob = _blob(random_model)
    blob["potential"]["2.weight"] = blob["potential"]["2.weight"].clone()
    blob["potential"]["2.weight"][3, 5] = float("nan")
    torch.save(blob, tmp_path / "nan.pt")
    with pytest.raises(ValueError, match="nan.pt: potential network tensor 2.weight has non-finite values"):
        GameModel.load(tmp_path / "nan.pt")
    blob = _blob(random_model)
    blob["meta"]["normaliser"]["feature_std"] = [0.0] * len(blob["meta"]["normaliser"]["feature_std"])
    torch.save(blob, tmp_path / "zero_std.pt")
    with pytest.raises(ValueError, match="zero_std.pt: .*(standard deviation|std)"):
        GameModel.load(tmp_path / "zero_std.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a model")
    with pytest.raises(ValueError, match="junk.pt: not a readable torch file"):
        GameModel.load(tmp_path / "junk.pt")
    torch.save({"something": 1}, tmp_path / "foreign.pt")
    with pytest.raises(ValueError, match="foreign.pt: not a"):
        GameModel.load(tmp_path / "foreign.pt")


# -- inference -------------------------------------------------------------------------------------------
def test_numpy_gradient_equals_torch_autograd(trained):
    model = trained[0]
    fast = numpy_potential(model)
    rng = np.random.default_rng(0)
    for _ in range(5):
        z = rng.normal(size=30)
        value, grad = fast.forward_gradient(z)
        zt = torch.tensor(z, dtype=torch.float32, requires_grad=True)
        out = model.potential(zt[None])[0, 0]
        (expected,) = torch.autograd.grad(out, zt)
        assert value == pytest.approx(float(out.detach()), rel=1e-5, abs=1e-5)
        np.testing.assert_allclose(grad, expected.double().numpy(), rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("joint", [False, True])
def test_ascent_increases_phi_and_stays_in_range(yas, random_model, joint):
    ego, opponents = scenario()
    start = Theta(0.9, 0.2, 0.4, 0.1)
    config = replace(load_ascent_config(), joint=joint, tol=0.0)
    none = solve(random_model, yas, ego, opponents, start, replace(load_ascent_config(), max_iterations=0, joint=joint))
    assert none.iterations == 0 and none.theta == start
    result = solve(random_model, yas, ego, opponents, start, config)
    assert result.phi > none.phi
    assert 1 <= result.iterations <= 20
    assert np.all(result.thetas >= THETA_LOW) and np.all(result.thetas <= THETA_HIGH)
    if not joint:
        np.testing.assert_allclose(result.thetas[1:], np.tile(Theta.middle().as_array(), (2, 1)))
    # Phi reported is Phi at theta*.
    x = joint_features(yas, [ego.s_m, opponents[0].s_m, opponents[1].s_m], [ego.d_m, 2.0, -1.5], [45.0, 50.0, 40.0], [0.0] * 3, result.thetas)
    assert result.phi == pytest.approx(float(random_model.potential_m(x)[0]), rel=1e-4, abs=1e-3)
    # The IRP belongs to theta*.
    assert result.irp.irp.s_m[0] == ego.s_m and np.any(result.irp.irp.d_m != 0.0)


def test_backends_agree_and_warm_start_converges(yas, random_model):
    ego, opponents = scenario()
    fast = solve(random_model, yas, ego, opponents, None, replace(load_ascent_config(), tol=0.0))
    slow = solve(random_model, yas, ego, opponents, None, replace(load_ascent_config(), tol=0.0, backend="torch"))
    np.testing.assert_allclose(fast.theta.as_array(), slow.theta.as_array(), rtol=1e-4, atol=1e-4)
    assert fast.phi == pytest.approx(slow.phi, rel=1e-5)
    again = solve(random_model, yas, ego, opponents, fast.theta, replace(load_ascent_config(), tol=1e-2, step_size=1e-3))
    assert again.iterations < 20 and again.phi >= fast.phi - 1e-6
    with pytest.raises(ValueError, match="backend"):
        replace(load_ascent_config(), backend="jax")
    with pytest.raises(ValueError, match="theta_prev"):
        solve(random_model, yas, ego, opponents, np.zeros(3))


@pytest.mark.parametrize("track", ["YasMarina", "Monza"])
@pytest.mark.parametrize("joint", [False, True])
def test_compiled_ascent_agrees_with_the_numpy_reference(track, joint):
    """The shipped model on 50 random states: the same steps, theta* and Phi up to float32 rounding (the
    compiled sums run in another order, so a near-tie of the accept test may go the other way: at most
    one state in 50 may differ by more than 1e-4, and none by more than 1e-2)."""
    from hybrid_planner_ros.sim import cached_reference

    model, ref = GameModel.load("models/game_model.pt"), cached_reference(track)
    base = replace(load_ascent_config(), joint=joint, tol=0.0)
    rng = np.random.default_rng(11)
    differences = []
    for _ in range(50):
        s0 = float(rng.uniform(0.0, ref.length_m))
        ego = AgentState(s0, float(rng.uniform(-3.0, 3.0)), float(rng.uniform(20.0, 80.0)))
        opponents = [
            AgentState(s0 + float(rng.uniform(-40.0, 40.0)), float(rng.uniform(-3.0, 3.0)), float(rng.uniform(20.0, 80.0)))
            for _ in range(int(rng.integers(0, 3)))
        ]
        start = Theta.from_normalised(rng.uniform(0.0, 1.0, 4))
        reference = solve(model, ref, ego, opponents, start, replace(base, backend="numpy"))
        fast = solve(model, ref, ego, opponents, start, replace(base, backend="compiled"))
        differences.append(float(np.max(np.abs(fast.thetas - reference.thetas))))
        assert fast.phi == pytest.approx(reference.phi, abs=1e-2)
        assert fast.phi >= solve(model, ref, ego, opponents, start, replace(base, max_iterations=0)).phi - 1e-4
    differences = np.array(differences)
    assert np.sum(differences > 1e-4) <= 1 and np.max(differences) < 1e-2, differences


def test_compiled_ascent_is_the_default_backend():
    assert load_ascent_config().backend == "compiled"


def test_solve_with_fewer_opponents(yas, random_model):
    ego, opponents = scenario()
    alone = solve(random_model, yas, ego, [], None)
    np.testing.assert_array_equal(alone.irp.irp.d_m, 0.0)
    assert math.isfinite(alone.phi)
    one = solve(random_model, yas, ego, opponents[:1], None)
    assert one.irp.irp.d_m[0] > 0.0  # blocking towards the opponent on the left


# -- training --------------------------------------------------------------------------------------------
def test_value_training_lowers_the_loss(trained):
    model, history, train, held = trained
    assert history.shape == (300,)
    assert loss_reduction_pct(history) > 50.0
    assert model.info["value"]["iterations"] == 300
    # The warm-started potential of the trained model is still the sum of its values.
    x = held.features()
    np.testing.assert_allclose(model.potential_m(x), model.value_m(x).sum(axis=1), rtol=1e-5, atol=1e-2)
    # Held-out error is well below the targets' spread.
    rmse = float(np.sqrt(np.mean((model.value_m(x) - held.targets_m) ** 2)))
    assert rmse < 0.5 * float(held.targets_m.std())


@pytest.mark.parametrize("method", ["gradient", "finite_difference"])
def test_potential_training_runs_and_lowers_the_loss(trained, method, tmp_path):
    model, _, train, held = trained
    before = estimate_alpha(model, held, seed=1)
    potential, history = train_potential(model, train, iterations=200, lr=1e-3, batch=64, seed=0, method=method)
    assert history.shape == (200,) and np.all(np.isfinite(history))
    assert loss_reduction_pct(history) > 10.0
    after = estimate_alpha(potential, held, seed=1)
    assert after.pairs == before.pairs == len(held) * 8
    assert after.mean_m < before.mean_m
    assert potential.info["potential"]["method"] == method
    assert all(p.requires_grad for p in model.values.parameters())
    png = plot_loss(history, tmp_path / f"{method}.png", f"potential ({method})")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    saved = GameModel.load(potential.save(tmp_path / "trained.pt"))
    assert saved.info["potential"]["method"] == method


def test_training_arguments_are_checked(data):
    with pytest.raises(ValueError, match="iterations"):
        train_value(data, iterations=0)
    with pytest.raises(ValueError, match="optimizer"):
        train_value(data, iterations=1, optimizer="rmsprop")
    model = GameModel.create(FeatureLayout(), Normaliser.fit(data.features(), data.targets_m))
    with pytest.raises(ValueError, match="method"):
        train_potential(model, data, iterations=1, method="other")


def test_adam_and_seeds_are_reproducible(data):
    a = train_value(data, iterations=20, batch=32, seed=5, optimizer="adam", lr=1e-3)[1]
    b = train_value(data, iterations=20, batch=32, seed=5, optimizer="adam", lr=1e-3)[1]
    np.testing.assert_array_equal(a, b)


def test_bench_irp_reports_the_json_fields():
    import argparse

    from hybrid_planner_ros.tools.bench_irp import bench_irp

    out = bench_irp(argparse.Namespace(repeat=3, warmup=1, seed=0, track="YasMarina"))
    assert out["name"] == "irp" and out["opponents"] == 2 and out["iterations"] == 20 and out["n"] == 3
    assert out["irp_points"] == 126 and out["backend"] == load_ascent_config().backend == "compiled"
    assert 0.0 < out["median_ms"] <= out["p95_ms"] <= out["p99_ms"]


def test_datasets_of_several_tracks_join_with_each_tracks_own_gaps(yas, monza, tmp_path):
    """GameDataset.across_tracks: the joined rows give the same features as each track's rows on their own lap
    (the gaps of Yas Marina and Monza wrap at different lengths), episode ids stay whole and unique, and
    load_dataset joins comma-separated folders the same way."""
    from hybrid_planner_ros.game.dataset import load_dataset

    parts = [synthetic_dataset(yas, 60, seed=1), synthetic_dataset(monza, 60, seed=2)]
    joined = GameDataset.across_tracks(parts)
    assert joined.track == f"{yas.name}+{monza.name}" and len(joined) == 120
    np.testing.assert_allclose(joined.features(), np.concatenate([p.features() for p in parts]), atol=1e-8)
    episodes = [set(p.rows["episode"].tolist()) for p in parts]
    assert episodes[0] & episodes[1]  # the parts share ids before the join ...
    assert len(set(joined.rows["episode"].tolist())) == len(episodes[0]) + len(episodes[1])  # ... and not after
    train, held = joined.split(0.25, seed=0)
    assert not set(train.rows["episode"].tolist()) & set(held.rows["episode"].tolist())
    for k, part in enumerate(parts):
        part.save(tmp_path / f"track{k}" / "shard_0000")
    loaded = load_dataset(f"{tmp_path / 'track0'},{tmp_path / 'track1'}")
    np.testing.assert_allclose(loaded.features(), joined.features())
    with pytest.raises(ValueError, match="different lookaheads"):
        GameDataset.across_tracks([parts[0], GameDataset(monza.name, monza.length_m, 20.0, parts[1].rows)])


# -- the potential's numpy snapshot (game/potential.py) ----------------------------------------------------
@pytest.fixture
def model_file(tmp_path, monkeypatch, random_model):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "cache"))
    return random_model.save(tmp_path / "model.pt")


def test_the_snapshot_gives_the_models_theta_bit_for_bit(yas, random_model, model_file, monkeypatch):
    first = load_potential(model_file)  # reads the .pt, writes the snapshot
    assert snapshot_path(first.sha256).is_file() and first.sha256 == file_sha256(model_file)

    def no_torch_load(*args, **kwargs):
        raise AssertionError("the snapshot should have been read, not the model file")

    monkeypatch.setattr(GameModel, "load", no_torch_load)
    second = load_potential(model_file)
    assert isinstance(second, PotentialWeights) and second.model_file == model_file
    rng = np.random.default_rng(5)
    for backend in ("numpy", "compiled"):
        config = replace(load_ascent_config(), backend=backend)
        for _ in range(10):
            ego = AgentState(float(rng.uniform(0.0, yas.length_m)), float(rng.uniform(-3, 3)), float(rng.uniform(20, 70)))
            opponents = [AgentState(ego.s_m + float(rng.uniform(-40, 40)), float(rng.uniform(-3, 3)), float(rng.uniform(20, 70))) for _ in range(2)]
            expected = solve(random_model, yas, ego, opponents, None, config)
            for potential in (first, second):
                got = solve(potential, yas, ego, opponents, None, config)
                assert got.theta == expected.theta and got.phi == expected.phi and got.iterations == expected.iterations
                np.testing.assert_array_equal(got.irp.irp.d_m, expected.irp.irp.d_m)
    monkeypatch.undo()
    # The torch backend reads the model file behind the snapshot.
    ego, opponents = scenario()
    config = replace(load_ascent_config(), backend="torch")
    assert solve(second, yas, ego, opponents, None, config).theta == solve(random_model, yas, ego, opponents, None, config).theta


def test_a_bad_or_stale_snapshot_is_rebuilt_from_the_model_file(random_model, model_file, tmp_path):
    digest = load_potential(model_file).sha256
    snapshot_path(digest).write_bytes(b"broken")
    again = load_potential(model_file)
    assert again.sha256 == digest and PotentialWeights.load(snapshot_path(digest)).sha256 == digest
    (tmp_path / "broken.npz").write_bytes(b"x")
    with pytest.raises(ValueError, match="broken.npz: unreadable"):
        PotentialWeights.load(tmp_path / "broken.npz")
    # Another model in the same file is another snapshot.
    other = GameModel.create(random_model.layout, random_model.normaliser, seed=8).save(model_file)
    changed = load_potential(other)
    assert changed.sha256 != digest and not np.array_equal(changed.weights[0], again.weights[0])
    with pytest.raises(FileNotFoundError, match="missing.pt"):
        load_potential(tmp_path / "missing.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a model")
    with pytest.raises(ValueError, match="junk.pt: not a readable torch file"):
        load_potential(tmp_path / "junk.pt")


def test_a_snapshot_that_cannot_be_written_costs_nothing_but_time(random_model, tmp_path, monkeypatch):
    (tmp_path / "not_a_dir").write_text("a file where the cache folder should be")
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "not_a_dir"))
    potential = load_potential(random_model.save(tmp_path / "model.pt"))
    np.testing.assert_array_equal(potential.weights[-1], random_model.potential[-1].weight.detach().numpy())


def test_with_its_snapshot_cached_the_potential_loads_without_torch(model_file):
    load_potential(model_file)
    code = (
        "import sys; from hybrid_planner_ros.game.potential import load_potential; "
        f"p = load_potential({str(model_file)!r}); print(len(p.weights), 'torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["4", "False"]
