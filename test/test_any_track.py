"""Any track: a centre-line CSV that is not vendored resolves like a vendored name, its safe race line is
computed once and cached (keyed by the file's content), and track_server publishes it."""

import pickle
import time

import numpy as np
import pytest

from hybrid_planner_ros.track import CACHE_ENV, TrackFileError, resolve_track, track_cache_dir
from hybrid_planner_ros.track import raceline as raceline_module
from hybrid_planner_ros.track.resolve import centerline_file, safe_raceline_key

STRAIGHT_M, RADIUS_M, WIDTH_M = 300.0, 100.0, 12.0


def write_stadium(path, straight_m=STRAIGHT_M, radius_m=RADIUS_M, width_m=WIDTH_M, ds_m=5.0):
    """A stadium-shaped closed centre line (two straights, two half circles; 1.2 km) as racetrack-database CSV."""
    n_straight, n_arc = int(straight_m / ds_m), int(np.pi * radius_m / ds_m)
    along = np.arange(n_straight) * ds_m - straight_m / 2
    arc = np.pi * np.arange(n_arc) / n_arc
    x = np.concatenate([along, straight_m / 2 + radius_m * np.sin(arc), -along, -straight_m / 2 - radius_m * np.sin(arc)])
    y = np.concatenate([np.full(n_straight, -radius_m), -radius_m * np.cos(arc), np.full(n_straight, radius_m), radius_m * np.cos(arc)])
    rows = "".join(f"{a:.3f},{b:.3f},{width_m / 2},{width_m / 2}\n" for a, b in zip(x, y))
    path.write_text("# x_m,y_m,w_tr_right_m,w_tr_left_m\n" + rows)
    return path


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv(CACHE_ENV, str(folder))
    return folder


@pytest.fixture
def stadium(tmp_path):
    return write_stadium(tmp_path / "stadium.csv")


def cached_files(cache):
    return sorted((cache / "racelines_safe").glob("*"))


def test_cache_dir_comes_from_the_environment(cache, monkeypatch):
    assert track_cache_dir() == cache
    monkeypatch.delenv(CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(cache.parent / "xdg"))
    assert track_cache_dir() == cache.parent / "xdg" / "hybrid_planner_ros"


def test_csv_track_resolves_with_a_safe_line_computed_once_then_read_from_the_cache(cache, stadium, monkeypatch):
    ref = resolve_track(str(stadium))
    assert ref.name == "stadium" and ref.spec == str(stadium)
    expected_length = 2 * STRAIGHT_M + 2 * np.pi * RADIUS_M
    assert 0.9 * expected_length < ref.length_m < expected_length
    assert min(ref.w_left_m.min(), ref.w_right_m.min()) >= 0.5 * 1.9 + raceline_module.SAFE_CLEARANCE_M
    files = cached_files(cache)
    assert len(files) == 1 and files[0].name.startswith("stadium-") and files[0].suffix == ".csv"  # no temporary left

    def no_qp(*args, **kwargs):
        raise AssertionError("the safe race line was computed again instead of read from the cache")

    monkeypatch.setattr(raceline_module, "safe_raceline", no_qp)
    again = resolve_track(stadium)
    np.testing.assert_allclose(again.x_m, ref.x_m, atol=1e-5)
    np.testing.assert_allclose(again.v_ref_mps, ref.v_ref_mps, atol=1e-3)
    assert cached_files(cache) == files


def test_cache_key_follows_the_file_content_and_the_car(cache, stadium):
    resolve_track(stadium)
    first = cached_files(cache)
    write_stadium(stadium, width_m=14.0)  # same path, other content
    wider = resolve_track(stadium)
    assert len(cached_files(cache)) == 2 and set(first) < set(cached_files(cache))
    assert min(wider.w_left_m.min(), wider.w_right_m.min()) > 1.45
    content = stadium.read_bytes()
    assert safe_raceline_key(content, 1.9) != safe_raceline_key(content, 2.0)
    assert safe_raceline_key(content, 1.9) != safe_raceline_key(content + b"\n", 1.9)


def test_a_broken_cache_file_is_recomputed(cache, stadium):
    ref = resolve_track(stadium)
    (cached,) = cached_files(cache)
    cached.write_text("# x_m,y_m\n1,2\n")  # e.g. a disk that filled up under an older writer
    again = resolve_track(stadium)
    np.testing.assert_allclose(again.x_m, ref.x_m, atol=1e-5)


def test_explicit_raceline_csv_is_used_and_leaves_no_spec(cache, stadium):
    resolve_track(stadium)
    (line,) = cached_files(cache)
    ref = resolve_track(stadium, raceline_csv=line)
    assert ref.name == "stadium" and ref.spec == ""


@pytest.mark.parametrize("spec", ["Nowhere", "missing/track.csv"])
def test_unknown_name_or_missing_file_is_a_clear_error(cache, spec):
    with pytest.raises(TrackFileError) as info:
        resolve_track(spec)
    message = str(info.value)
    assert message.startswith(spec) and "file not found" in message and "Monza, Sakhir" in message and "YasMarina, Zandvoort" in message
    assert not cache.exists()


def test_bad_csv_track_names_its_file(tmp_path, cache):
    bad = tmp_path / "bad.csv"
    bad.write_text("# x_m,y_m,w_tr_right_m,w_tr_left_m\n" + "1,2,3,4\n" * 12 + "1,2,3\n")
    with pytest.raises(TrackFileError, match=f"^{bad}:14: expected 4"):
        resolve_track(bad)
    with pytest.raises(ValueError, match="only the computed 'safe'"):
        resolve_track(write_stadium(tmp_path / "s.csv"), raceline="tum")


def test_vendored_names_resolve_to_their_files():
    assert centerline_file("Monza").name == "Monza.csv"


def test_cached_reference_takes_a_csv_path_and_providers_pickle_it_by_spec(cache, stadium):
    from hybrid_planner_ros.game.irp import Theta
    from hybrid_planner_ros.game.providers import FixedThetaIRP
    from hybrid_planner_ros.sim import RandomSettings, cached_reference, cached_vehicle, randomized_scenarios

    ref = cached_reference(str(stadium))
    assert cached_reference(str(stadium)) is ref and ref.name == "stadium"
    provider = FixedThetaIRP(ref, Theta(0.975, 0.65, 0.255, 0.5))
    blob = pickle.dumps(provider)
    assert len(blob) < 10_000  # the spec travels, not the arrays
    assert pickle.loads(blob).ref is ref
    (scenario,) = randomized_scenarios(ref, cached_vehicle(), RandomSettings(n_episodes=1))
    assert cached_reference(scenario.track_name) is ref


def test_track_server_publishes_a_csv_track(cache, stadium):
    import rclpy
    from hybrid_planner_msgs.msg import Track
    from nav_msgs.msg import Path
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from hybrid_planner_ros.nodes.common import LATCHED_QOS
    from hybrid_planner_ros.nodes.track_server import TrackServer

    rclpy.init()
    try:
        server = TrackServer(parameter_overrides=[Parameter("track", value=str(stadium)), Parameter("ds_m", value=2.0)])
        listener = Node("any_track_listener")
        got = {}
        for topic, kind in (("track", Track), ("raceline", Path)):
            listener.create_subscription(kind, topic, lambda msg, topic=topic: got.setdefault(topic, msg), LATCHED_QOS)
        executor = SingleThreadedExecutor()
        for node in (server, listener):
            executor.add_node(node)
        deadline = time.monotonic() + 10
        while len(got) < 2 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        assert set(got) == {"track", "raceline"}
        assert got["track"].name == "stadium" and len(got["track"].s) == server.reference.n
        assert abs(got["track"].length - server.reference.length_m) < 1e-6
        assert len(cached_files(cache)) == 1
        for node in (server, listener):
            node.destroy_node()
    finally:
        rclpy.try_shutdown()
