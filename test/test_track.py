"""Track model: Frenet conversions, curvature, speed profile, race line safety and file errors."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import NUMPY_FLOAT64_IS_LIBM, REPO
from hybrid_planner_ros.track import vendored_track_names, TrackFileError, build_reference, load_centerline, load_raceline, load_track
from hybrid_planner_ros.track.io import Centerline, vendored_paths
from hybrid_planner_ros.track.reference import resample_closed_curve
from hybrid_planner_ros.track.speed_profile import speed_profile
from hybrid_planner_ros.vehicle import ConfigError, VehicleParams, load_vehicle


def wrapped_gap(a, b, length):
    return np.abs((a - b + 0.5 * length) % length - 0.5 * length)


def inside_points(ref, s_frac, d_frac):
    """Frenet points inside the bounds: d_frac in [-1, 1] of the width on that side (kept 5 cm inside)."""
    s = np.asarray(s_frac) * ref.length_m
    width = np.where(np.asarray(d_frac) >= 0, ref.interp(ref.w_left_m, s), ref.interp(ref.w_right_m, s))
    return s, np.asarray(d_frac) * np.maximum(width - 0.05, 0.0)


@pytest.mark.parametrize("track", ["yas", "monza"])
@settings(max_examples=60, deadline=None)
@given(data=st.lists(st.tuples(st.floats(0.0, 0.999999), st.floats(-1.0, 1.0)), min_size=1, max_size=200))
def test_frenet_round_trip_within_1cm(request, track, data):
    ref = request.getfixturevalue(track)
    s, d = inside_points(ref, [p[0] for p in data], [p[1] for p in data])
    x, y = ref.to_cartesian(s, d)
    for hint in (None, s + 7.0):
        s2, d2 = ref.to_frenet(x, y, s_hint_m=hint)
        assert np.all(wrapped_gap(s2, s, ref.length_m) < 0.01)
        assert np.all(np.abs(d2 - d) < 0.01)
        x2, y2 = ref.to_cartesian(s2, d2)
        assert np.all(np.hypot(x2 - x, y2 - y) < 0.01)


def test_frenet_is_right_at_the_start_finish_wrap(yas):
    s = np.array([yas.length_m - 0.3, yas.length_m - 1e-6, 0.0, 0.2, 1.7])
    d = np.array([2.0, -1.0, 0.5, -2.0, 1.0])
    x, y = yas.to_cartesian(s, d)
    s2, d2 = yas.to_frenet(x, y)
    assert np.all(wrapped_gap(s2, s, yas.length_m) < 1e-6)
    assert np.all((s2 >= 0) & (s2 < yas.length_m))
    np.testing.assert_allclose(d2, d, atol=1e-6)
    # s beyond one lap or negative wraps onto the same point.
    np.testing.assert_allclose(yas.to_cartesian(s + yas.length_m, d), (x, y), atol=1e-6)
    np.testing.assert_allclose(yas.to_cartesian(s - yas.length_m, d), (x, y), atol=1e-6)


def test_hint_keeps_points_on_their_branch_where_branches_are_close(yas):
    # The two race-line samples closest in space but far apart in s (a hairpin or parallel straights).
    pts = np.column_stack([yas.x_m, yas.y_m])
    step = 5
    sub = pts[::step]
    dist = np.hypot(sub[:, None, 0] - sub[None, :, 0], sub[:, None, 1] - sub[None, :, 1])
    gap_s = wrapped_gap(yas.s_m[::step][:, None], yas.s_m[::step][None, :], yas.length_m)
    dist[gap_s < 150.0] = np.inf
    i, j = np.unravel_index(np.argmin(dist), dist.shape)
    s_a, s_b = yas.s_m[::step][i], yas.s_m[::step][j]
    # A point a few metres off branch A towards branch B is still on A when the hint says so.
    for s_true, d_true in ((s_a, 1.0), (s_a, -1.0), (s_b, 1.0), (s_b, -1.0)):
        x, y = yas.to_cartesian(s_true, d_true)
        s2, d2 = yas.to_frenet(x, y, s_hint_m=s_true + 15.0)
        assert wrapped_gap(s2, s_true, yas.length_m) < 0.01
        assert abs(d2 - d_true) < 0.01


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_curvature_sign_follows_turn_direction(direction):
    radius = 50.0
    angle = np.linspace(0.0, 2 * np.pi, 200, endpoint=False)
    x, y = radius * np.cos(direction * angle), radius * np.sin(direction * angle)
    _, _, yaw, kappa, length = resample_closed_curve(x, y, 1.0)
    np.testing.assert_allclose(kappa, direction / radius, rtol=1e-3)
    assert length == pytest.approx(2 * np.pi * radius, rel=1e-4)
    # Yas Marina is driven counter-clockwise: mostly left turns, net heading change +2 pi.
    assert np.sum(kappa) * length / kappa.size == pytest.approx(direction * 2 * np.pi, rel=1e-3)


def test_yas_marina_curvature_integrates_to_one_left_turn(yas):
    assert np.sum(yas.kappa_1pm) * yas.ds_m == pytest.approx(2 * np.pi, rel=1e-2)


@pytest.mark.parametrize("track", ["yas", "monza"])
def test_speed_profile_respects_vehicle_limits(request, track):
    ref = request.getfixturevalue(track)
    vehicle = load_vehicle()
    v = ref.v_ref_mps
    assert np.all(v > 5.0) and np.all(v <= vehicle.v_max_mps + 1e-9)
    ay = v**2 * np.abs(ref.kappa_1pm)
    assert np.all(ay <= vehicle.ay_max_mps2 * (1 + 1e-6))
    ax = (np.roll(v, -1) ** 2 - v**2) / (2 * ref.ds_m)
    drag = vehicle.drag_coeff_kgpm * v**2 / vehicle.mass_kg
    assert np.all(ax <= vehicle.ax_max_mps2 + 1e-6)
    assert np.all(ax + drag <= vehicle.power_w / (vehicle.mass_kg * v) + 1e-6)
    assert np.all(ax >= vehicle.ax_min_mps2 - drag - 1e-6)
    # Combined use of the tyre inside the ellipse when braking (drag does part of the braking); the
    # profile evaluates the ellipse at the segment's far end, hence the small tolerance.
    tyre_brake = np.maximum(-(ax + drag), 0.0) / -vehicle.ax_min_mps2
    ay_far = np.roll(v, -1) ** 2 * np.abs(np.roll(ref.kappa_1pm, -1))
    assert np.all(tyre_brake**2 + (np.maximum(ay, ay_far) / vehicle.ay_max_mps2) ** 2 <= 1.0 + 2e-2)


def test_speed_profile_on_a_circle_is_the_cornering_limit():
    vehicle = VehicleParams()
    kappa = np.full(500, 1.0 / 40.0)
    v = speed_profile(kappa, 1.0, vehicle)
    # At the lateral limit no grip is left to overcome drag, so the car settles just below it.
    assert np.all(v <= np.sqrt(vehicle.ay_max_mps2 * 40.0) + 1e-9)
    np.testing.assert_allclose(v, np.sqrt(vehicle.ay_max_mps2 * 40.0), rtol=1e-3)


@pytest.mark.parametrize("name", vendored_track_names())
def test_safe_raceline_keeps_half_width_plus_half_metre_from_edges(name):
    vehicle = load_vehicle()
    ref = load_track(name, raceline="safe")
    assert min(ref.w_left_m.min(), ref.w_right_m.min()) >= 0.5 * vehicle.width_m + 0.5
    if name in ("YasMarina", "Monza"):
        tum = load_track(name, raceline="tum")
        assert min(tum.w_left_m.min(), tum.w_right_m.min()) < 0.5 * vehicle.width_m  # why we have our own line


def test_a_tum_race_line_that_leaves_the_track_is_refused_with_where():
    """Austin's TUM line (for a point-like car) leaves our track model at s = 662 m; the safe line is used."""
    with pytest.raises(TrackFileError, match="race line leaves the track at s = 66"):
        load_track("Austin", raceline="tum")


def test_shipped_safe_raceline_is_what_the_command_computes(tmp_path):
    from hybrid_planner_ros.tools.track_cli import main

    assert main(["raceline", "--track", "YasMarina", "--out-dir", str(tmp_path)]) == 0
    ours = load_raceline(tmp_path / "YasMarina.csv")
    shipped = load_raceline(vendored_paths("YasMarina", "safe")[1])
    np.testing.assert_allclose(ours, shipped, atol=1e-5)


def write(tmp_path, text, name="track.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "body, line, words",
    [
        ("# x_m,y_m,w_tr_right_m,w_tr_left_m\n" + "1,2,3,4\n" * 12 + "1,2,3\n", 14, "expected 4"),
        ("# header\n" + "1,2,3,4\n" * 5 + "1,abc,3,4\n" + "1,2,3,4\n" * 6, 7, "not a number"),
        ("1,2,3,4\n" * 3 + "1,2,nan,4\n" + "1,2,3,4\n" * 8, 4, "non-finite"),
        ("# h\n\n" + "1,2,3,4\n" * 10 + "1,2,-3,4\n", 13, "positive"),
    ],
)
def test_malformed_centerline_names_file_and_line(tmp_path, body, line, words):
    path = write(tmp_path, body)
    with pytest.raises(TrackFileError) as info:
        load_centerline(path)
    assert str(info.value).startswith(f"{path}:{line}:")
    assert words in str(info.value)
    assert info.value.line == line


@pytest.mark.parametrize(
    "fault, words", [("moved", "off the line through its neighbours"), ("repeated", "repeats the previous"), ("width", "left width 40 m is far off")]
)
def test_centerline_outliers_are_refused_with_file_and_line(tmp_path, fault, words):
    """Yas Marina's centre line with one fault at data row 300: a point moved 50 m sideways, a point
    written twice, or a 40 m width where the track has about 6 m."""
    source = REPO / "config" / "tracks" / "centerlines" / "YasMarina.csv"
    lines = source.read_text().splitlines()
    data = [k for k, text in enumerate(lines) if text.strip() and not text.startswith("#")]
    row = data[300]
    x, y, right, left = (float(v) for v in lines[row].split(","))
    if fault == "moved":
        lines[row] = f"{x + 50.0},{y},{right},{left}"
    elif fault == "repeated":
        lines.insert(row + 1, lines[row])
    else:
        lines[row] = f"{x},{y},{right},40"
    path = tmp_path / "faulty.csv"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(TrackFileError) as info:
        load_centerline(path)
    expected_line = row + (2 if fault == "repeated" else 1)
    assert str(info.value).startswith(f"{path}:{expected_line}:") and words in str(info.value)


def test_missing_and_short_files_are_clear_errors(tmp_path):
    with pytest.raises(TrackFileError, match="file not found"):
        load_centerline(tmp_path / "nope.csv")
    with pytest.raises(TrackFileError, match="at least 10 points"):
        load_raceline(write(tmp_path, "1,2\n3,4\n"))
    with pytest.raises(TrackFileError, match="no vendored track 'Nowhere'"):
        load_track("Nowhere")


def test_raceline_outside_the_track_is_rejected():
    centre_path, _ = vendored_paths("YasMarina")
    centre = load_centerline(centre_path)
    far = np.column_stack([centre.x_m, centre.y_m]) + np.array([40.0, 0.0])
    with pytest.raises(ValueError, match="leaves the track"):
        build_reference("shifted", centre, far, VehicleParams())


def test_tracks_load_from_explicit_paths_like_by_name(yas):
    centre, line = vendored_paths("YasMarina", "safe")
    ref = load_track(centerline_path=centre, raceline_path=line)
    np.testing.assert_allclose(ref.x_m, yas.x_m)
    np.testing.assert_allclose(ref.v_ref_mps, yas.v_ref_mps)


def test_vehicle_yaml_errors(tmp_path):
    assert load_vehicle().width_m == 1.9
    with pytest.raises(ConfigError, match="unknown vehicle keys"):
        load_vehicle(write(tmp_path, "vehicle:\n  wingspan_m: 3\n", "v.yaml"))
    with pytest.raises(ConfigError, match="must be a number"):
        load_vehicle(write(tmp_path, "vehicle:\n  mass_kg: heavy\n", "v.yaml"))
    with pytest.raises(ConfigError, match="must be > 0"):
        load_vehicle(write(tmp_path, "vehicle:\n  mass_kg: -1\n", "v.yaml"))
    with pytest.raises(ConfigError, match="not found"):
        load_vehicle(tmp_path / "none.yaml")


def test_centerline_dataclass_is_plain_arrays():
    centre = load_centerline(vendored_paths("Monza")[0])
    assert isinstance(centre, Centerline) and centre.x_m.shape == centre.w_left_m.shape


def test_reference_at_gives_the_methods_values_bit_for_bit():
    from hybrid_planner_ros.sim import cached_reference

    ref = cached_reference("YasMarina")
    s = np.random.default_rng(2).uniform(-200.0, 2.5 * ref.length_m, 500)
    d = np.random.default_rng(3).uniform(-5.0, 5.0, 500)
    at = ref.at(s)
    np.testing.assert_array_equal(at.interp(ref.kappa_1pm), ref.interp(ref.kappa_1pm, s))
    np.testing.assert_array_equal(at.heading(), ref.heading(s))
    for mine, theirs in zip(at.to_cartesian(d), ref.to_cartesian(s, d)):
        np.testing.assert_array_equal(mine, theirs)


@pytest.mark.parametrize("track", ["YasMarina", "Monza"])
def test_the_compiled_poses_are_the_methods_values(track):
    """Reference.poses (a planned trajectory's pose) against at(s).to_cartesian(d) and at(s).heading() + arctan(tan)
    wrapped, the numpy formulation: bit for bit where numpy's trigonometry is libm's, 2 ulp elsewhere; on arc
    lengths of any lap, before the start, and headings up to +-89 degrees off the reference's."""
    from hybrid_planner_ros.sim import cached_reference

    ref = cached_reference(track)
    rng = np.random.default_rng(4)
    s = rng.uniform(-300.0, 3.0 * ref.length_m, 3000)
    s[:4] = [0.0, ref.length_m, -0.0, ref.length_m - 1e-12]
    d, tan = rng.uniform(-8.0, 8.0, s.size), np.tan(rng.uniform(-1.55, 1.55, s.size))
    at = ref.at(s)
    yaw = at.heading() + np.arctan(tan)
    expected = (*at.to_cartesian(d), np.mod(yaw + np.pi, 2.0 * np.pi) - np.pi)
    for mine, theirs in zip(ref.poses(s, d, tan), expected):
        if NUMPY_FLOAT64_IS_LIBM:
            np.testing.assert_array_equal(mine, theirs)
        else:
            np.testing.assert_array_max_ulp(mine, theirs, maxulp=2)


def test_the_projection_grid_is_cached_on_disk_and_a_bad_cache_file_is_rebuilt(tmp_path, monkeypatch):
    from dataclasses import replace

    from hybrid_planner_ros.sim import cached_reference

    monkeypatch.setenv("HYBRID_PLANNER_CACHE", str(tmp_path))
    base = cached_reference("YasMarina")
    for old in tmp_path.glob("frenet_grids/*.npy"):  # the race line's own build may have stored others
        old.unlink()
    built = replace(base)._lookup_grid()  # a copy has no grid yet
    (stored,) = (tmp_path / "frenet_grids").glob("*.npy")
    np.testing.assert_array_equal(np.load(stored), built[2])
    np.testing.assert_array_equal(replace(base)._lookup_grid()[2], built[2])  # loaded
    stored.write_bytes(b"not a grid")
    np.testing.assert_array_equal(replace(base)._lookup_grid()[2], built[2])  # rebuilt
    x, y = base.to_cartesian(np.array([100.0, 2000.0]), np.array([1.0, -2.0]))
    s, d = replace(base).to_frenet(x, y)
    np.testing.assert_allclose(s, [100.0, 2000.0], atol=1e-6)


def test_a_built_reference_is_cached_on_disk_and_used_only_for_the_same_inputs(tmp_path, monkeypatch):
    """build_reference stores its arrays in the track cache: a second build of the same inputs loads them (the
    same Reference, and no spline), other inputs (another vehicle) build their own, a bad file is rebuilt."""
    from dataclasses import fields, replace

    from hybrid_planner_ros.track import builder
    from hybrid_planner_ros.vehicle import load_vehicle

    monkeypatch.setenv("HYBRID_PLANNER_CACHE", str(tmp_path))
    vehicle = load_vehicle()
    centre_path, line_path = vendored_paths("Monza", "tum")
    centreline, line = load_centerline(centre_path), load_raceline(line_path)
    built = builder.build_reference("Monza", centreline, line, vehicle)
    (stored,) = (tmp_path / "references").glob("*.npz")

    def no_build(*args, **kwargs):
        raise AssertionError("built again")

    with monkeypatch.context() as patch:
        patch.setattr(builder, "_build_arrays", no_build)
        loaded = builder.build_reference("Monza", centreline, line, vehicle)
    for f in fields(built):
        if f.init and isinstance(getattr(built, f.name), np.ndarray):
            assert np.array_equal(getattr(loaded, f.name), getattr(built, f.name)), f.name
    assert loaded.length_m == built.length_m and loaded.name == built.name
    heavier = builder.build_reference("Monza", centreline, line, replace(vehicle, mass_kg=vehicle.mass_kg + 100.0))
    assert len(list((tmp_path / "references").glob("*.npz"))) == 2 and not np.array_equal(heavier.v_ref_mps, built.v_ref_mps)
    stored.write_bytes(b"not a build")
    assert np.array_equal(builder.build_reference("Monza", centreline, line, vehicle).v_ref_mps, built.v_ref_mps)


def test_the_twelve_tracks_of_the_database_are_vendored_with_their_licence():
    names = vendored_track_names()
    assert len(names) == 12 and {"YasMarina", "Monza", "Silverstone", "Zandvoort"} <= set(names)
    tracks = Path(__file__).resolve().parents[1] / "config" / "tracks"
    assert (tracks / "LICENSE").read_text().startswith("                   GNU LESSER GENERAL PUBLIC LICENSE")
    origin = (tracks / "ORIGIN.md").read_text()
    assert all(name in origin for name in names)


def _numpy_projection(ref, px, py, s, steps):
    """The projection as numpy formulated it before frenet_kernel, kept as its reference: the same Newton slide
    from s, the nearest sample, then the point solved on the segment after it or the one before it."""
    s = s.copy()
    for _ in range(steps):
        k, u = ref._segment(s)
        k1 = (k + 1) % ref.n
        rx = ref.x_m[k] + u * ref._seg_dx[k] - px
        ry = ref.y_m[k] + u * ref._seg_dy[k] - py
        tx, ty = ref._ny[k], -ref._nx[k]
        along = -(rx * tx + ry * ty)
        lateral = -(-rx * ty + ry * tx)
        kappa = ref.kappa_1pm[k] * (1.0 - u) + ref.kappa_1pm[k1] * u
        s += along / np.maximum(1.0 - kappa * lateral, 0.2)
    k = np.rint(np.mod(s, ref.length_m) / ref.ds_m).astype(np.int64) % ref.n

    def fraction(px, py, k):
        qx, qy = px - ref.x_m[k], py - ref.y_m[k]
        a1 = qx * ref._seg_dny[k] - qy * ref._seg_dnx[k] - ref._seg_cross_dn0[k]
        a0 = qx * ref._ny[k] - qy * ref._nx[k]
        disc = np.sqrt(np.maximum(a1 * a1 - 4.0 * ref._seg_a2[k] * a0, 0.0))
        denom = a1 + np.copysign(disc, a1)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(np.abs(denom) > 1e-15, -2.0 * a0 / denom, 0.0)

    u = fraction(px, py, k)
    before = u < 0.0
    k_prev = (k[before] - 1) % ref.n
    k[before], u[before] = k_prev, fraction(px[before], py[before], k_prev)
    u = np.clip(u, 0.0, 1.0)
    fx, fy = ref.x_m[k] + u * ref._seg_dx[k], ref.y_m[k] + u * ref._seg_dy[k]
    nx, ny = ref._nx[k] + u * ref._seg_dnx[k], ref._ny[k] + u * ref._seg_dny[k]
    d = ((px - fx) * nx + (py - fy) * ny) / np.hypot(nx, ny)
    return np.mod(ref.s_m[k] + u * ref.ds_m, ref.length_m), d


@pytest.mark.parametrize("track", ["yas", "monza"])
def test_the_compiled_projection_gives_numpys_bits(request, track):
    ref = request.getfixturevalue(track)
    rng = np.random.default_rng(3)
    n = 20000
    s_true, d_true = rng.uniform(0.0, ref.length_m, n), rng.uniform(-15.0, 15.0, n)
    x, y = ref.to_cartesian(s_true, d_true)
    x, y = x + rng.normal(0.0, 0.5, n), y + rng.normal(0.0, 0.5, n)
    x[:2], y[:2] = [1e9, -3e5], [1e9, 2e4]  # far off the track: the slide still ends on a segment
    hint = s_true + rng.normal(0.0, 5.0, n)
    for s_hint, steps in ((hint, 4), (None, 2)):
        got_s, got_d = ref.to_frenet(x, y, s_hint_m=s_hint)
        start = hint if s_hint is not None else ref._coarse_s(x, y)
        want_s, want_d = _numpy_projection(ref, x, y, start, steps)
        assert np.array_equal(got_s.view(np.int64), want_s.view(np.int64))
        assert np.array_equal(got_d.view(np.int64), want_d.view(np.int64))


def test_a_point_that_is_not_finite_is_a_clear_error(yas):
    with pytest.raises(ValueError, match="not finite"):
        yas.to_frenet(np.array([np.nan]), np.array([0.0]))
    with pytest.raises(ValueError, match="hint is not finite"):
        yas.to_frenet(np.array([0.0]), np.array([0.0]), s_hint_m=np.array([np.inf]))
