"""Behaviour of the Frenet sampling planner core (hybrid_planner_ros.planning); no timing assertions."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybrid_planner_ros.planning import (
    IRP,
    FrenetState,
    Predictions,
    SamplingPlanner,
    braking_trajectory,
    candidate_costs,
    check_feasibility,
    evaluate,
    frenet_kinematics,
    load_planner_config,
    opponents_at,
    plan,
    quartic_coefficients,
    quintic_coefficients,
)
from hybrid_planner_ros.track import load_track
from hybrid_planner_ros.vehicle import ConfigError, load_vehicle

STRAIGHT_S_M = 1900.0  # Yas Marina: the long straight runs from about s = 1600 m to 2690 m
CAR_LENGTH_M, CAR_WIDTH_M = 5.2, 1.9
finite = st.floats(-50.0, 50.0, allow_nan=False)


@pytest.fixture(scope="module")
def ref():
    return load_track("YasMarina")


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle()


@pytest.fixture(scope="module")
def planner(ref, vehicle):
    return SamplingPlanner.create(ref, vehicle, load_planner_config())


def v_ref(ref, s_m: float) -> float:
    return float(ref.interp(ref.v_ref_mps, np.array(s_m)))


def shrunk_bounds(ref, vehicle, s_m, margin_m=0.2):
    h = 0.5 * vehicle.width_m + margin_m
    return -ref.interp(ref.w_right_m, s_m) + h, ref.interp(ref.w_left_m, s_m) - h


# -- polynomial families --------------------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(s0=st.floats(0.0, 5000.0), v0=st.floats(0.0, 80.0), a0=st.floats(-20.0, 15.0), v1=st.floats(0.0, 90.0), horizon=st.floats(0.5, 6.0))
def test_quartic_matches_start_and_end_state(s0, v0, a0, v1, horizon):
    coeffs = quartic_coefficients(s0, v0, a0, np.array([v1]), horizon)
    s, s_dot, s_ddot = evaluate(coeffs, np.array([0.0, horizon]))
    assert s[0, 0] == pytest.approx(s0, abs=1e-9)
    assert s_dot[0, 0] == pytest.approx(v0, abs=1e-9)
    assert s_ddot[0, 0] == pytest.approx(a0, abs=1e-9)
    assert s_dot[0, 1] == pytest.approx(v1, abs=1e-9)
    assert s_ddot[0, 1] == pytest.approx(0.0, abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(d0=finite, v0=st.floats(-10.0, 10.0), a0=st.floats(-10.0, 10.0), d1=finite, horizon=st.floats(0.5, 6.0))
def test_quintic_matches_start_and_end_state(d0, v0, a0, d1, horizon):
    coeffs = quintic_coefficients(d0, v0, a0, np.array([[d1, -d1]]), horizon)
    d, d_dot, d_ddot = evaluate(coeffs, np.array([0.0, horizon]))
    np.testing.assert_allclose(d[..., 0], d0, atol=1e-9)
    np.testing.assert_allclose(d_dot[..., 0], v0, atol=1e-9)
    np.testing.assert_allclose(d_ddot[..., 0], a0, atol=1e-9)
    np.testing.assert_allclose(d[0, :, 1], [d1, -d1], atol=1e-9)
    np.testing.assert_allclose(d_dot[..., 1], 0.0, atol=1e-9)
    np.testing.assert_allclose(d_ddot[..., 1], 0.0, atol=1e-9)


def test_candidate_pool_layout_and_end_states(planner, ref):
    state = FrenetState(STRAIGHT_S_M, 60.0, 1.0, 1.5, 0.5, -0.2)
    cands = planner.candidates(state)
    assert cands.n_candidates == 1200 and cands.d_m.shape == (2, 15, 40, 30)
    np.testing.assert_allclose(cands.t_s, 0.1 * np.arange(1, 31), atol=1e-12)
    # End speeds: 39 spread from 1 m/s to min(1.2 max(v0, v_rl), v_max), then the race line's speed.
    v_rl = v_ref(ref, STRAIGHT_S_M)
    np.testing.assert_allclose(cands.end_speeds_mps[:39], np.linspace(1.0, min(1.2 * max(60.0, v_rl), 80.0), 39))
    assert cands.end_speeds_mps[39] == pytest.approx(v_rl)
    np.testing.assert_allclose(cands.s_dot_mps[:, -1], cands.end_speeds_mps, atol=1e-9)
    np.testing.assert_allclose(cands.s_ddot_mps2[:, -1], 0.0, atol=1e-9)
    # Both sets end at the sampled offsets (the last one the race line); set 0 ends parallel to the race line.
    for k in range(2):
        np.testing.assert_allclose(cands.d_m[k, ..., -1], cands.end_offsets_m, atol=1e-9)
    assert np.all(cands.end_offsets_m[-1] == 0.0)
    np.testing.assert_allclose(cands.d_dot_mps[0, ..., -1], 0.0, atol=1e-9)
    np.testing.assert_allclose(cands.d_ddot_mps2[0, ..., -1], 0.0, atol=1e-9)
    # Lateral start matches to O(dt^3) in both sets (the blend of set 1 and its two derivatives vanish at 0).
    dt = 0.1
    d_taylor = state.d_m + state.d_dot_mps * dt + 0.5 * state.d_ddot_mps2 * dt * dt
    assert np.all(np.abs(cands.d_m[..., 0] - d_taylor) < 0.05)


def test_kinematics_of_a_constant_offset_on_a_circle():
    kappa_ref, d, s_dot = 0.02, 5.0, 30.0
    kin = frenet_kinematics(np.array(s_dot), np.array(0.0), np.array(d), np.array(0.0), np.array(0.0), np.array(kappa_ref), np.array(0.0))
    assert kin.kappa_1pm == pytest.approx(kappa_ref / (1.0 - kappa_ref * d))
    assert kin.v_mps == pytest.approx(s_dot * (1.0 - kappa_ref * d))
    assert kin.ax_mps2 == pytest.approx(0.0)
    assert kin.ay_mps2 == pytest.approx(kin.v_mps**2 * kin.kappa_1pm)


def test_chosen_trajectory_kinematics_match_its_map_path(planner, ref):
    state = FrenetState(350.0, 40.0, 0.0, 1.0, 0.0, 0.0)
    result = planner.plan(state)
    dt = 0.1
    x, y = result.x_m, result.y_m
    speed_fd = np.hypot(np.diff(x), np.diff(y)) / dt
    np.testing.assert_allclose(speed_fd, 0.5 * (result.v_mps[1:] + result.v_mps[:-1]), rtol=0.02)
    heading_fd = np.arctan2(np.diff(y), np.diff(x))
    mid_yaw = result.yaw_rad[:-1] + 0.5 * np.angle(np.exp(1j * (result.yaw_rad[1:] - result.yaw_rad[:-1])))
    assert np.max(np.abs(np.angle(np.exp(1j * (heading_fd - mid_yaw))))) < 0.02


# -- selection ------------------------------------------------------------------------------------------
def test_chosen_trajectory_stays_inside_the_shrunk_bounds(planner, ref, vehicle):
    rng = np.random.default_rng(3)
    checked = 0
    for s0 in rng.uniform(0.0, ref.length_m, 25):
        low, high = shrunk_bounds(ref, vehicle, s0)
        d0 = rng.uniform(low, high)
        result = planner.plan(FrenetState(float(s0), 0.75 * v_ref(ref, s0), 0.0, float(d0), 0.0, 0.0))
        if result.fallback:
            continue
        checked += 1
        low, high = shrunk_bounds(ref, vehicle, result.s_m)
        assert np.all(result.d_m >= low - 1e-9) and np.all(result.d_m <= high + 1e-9)
        assert np.all(np.abs(result.kappa_1pm) <= vehicle.max_curvature_1pm + 1e-12)
        counts = result.counts
        assert counts.total == 1200
        assert counts.removed_curvature + counts.removed_bounds + counts.removed_acceleration + counts.feasible == 1200
    assert checked >= 20


def test_alone_on_a_straight_converges_to_the_race_line_at_target_speed(planner, ref):
    state = FrenetState(STRAIGHT_S_M, 0.85 * v_ref(ref, STRAIGHT_S_M), 0.0, 3.0, 0.0, 0.0)
    offsets, ratios = [], []
    for _ in range(60):  # 6 s closed loop, advancing 0.1 s along each chosen trajectory
        result = planner.plan(state)
        assert not result.fallback
        state = result.state_at(0)
        offsets.append(abs(state.d_m))
        ratios.append(state.s_dot_mps / v_ref(ref, state.s_m))
    assert offsets[-1] < 0.1 and max(offsets[-20:]) < 0.3
    assert 0.97 < ratios[-1] < 1.02
    assert ratios[-1] > ratios[0] + 0.1


@pytest.mark.parametrize(("v_ego_mps", "v_opp_mps", "gap_m"), [(60.0, 45.0, 40.0), (70.0, 40.0, 60.0), (55.0, 50.0, 25.0), (50.0, 49.0, 20.0)])
def test_behind_a_slower_car_it_overtakes_or_slows_and_never_hits_it(planner, v_ego_mps, v_opp_mps, gap_m):
    state = FrenetState(STRAIGHT_S_M, v_ego_mps, 0.0, 0.0, 0.0, 0.0)
    s_opp = STRAIGHT_S_M + gap_m
    t_pred = np.arange(0.0, 3.05, 0.1)
    gaps = []
    for _ in range(80):
        predictions = Predictions(t_pred, (s_opp + v_opp_mps * t_pred)[None, :], np.zeros((1, t_pred.size)))
        result = planner.plan(state, predictions)
        state = result.state_at(0)
        s_opp += 0.1 * v_opp_mps
        gap_s, gap_d = state.s_m - s_opp, state.d_m
        assert not (abs(gap_s) < CAR_LENGTH_M and abs(gap_d) < CAR_WIDTH_M), f"collision: ds={gap_s:.2f} dd={gap_d:.2f}"
        gaps.append(gap_s)
    overtook = gaps[-1] > CAR_LENGTH_M
    stayed_behind = max(gaps) < -CAR_LENGTH_M
    assert overtook or stayed_behind


def test_soft_fallback_with_an_absurd_curvature_limit(ref, vehicle):
    strict = dataclasses.replace(vehicle, max_curvature_1pm=1e-6)
    config = load_planner_config()
    state = FrenetState(400.0, 25.0, 0.0, 0.0, 0.0, 0.0)  # in a bend
    result = plan(ref, strict, config, state)
    assert result.fallback and not result.braking
    assert result.counts.feasible == 0 and result.counts.removed_curvature == 1200
    feas = check_feasibility(SamplingPlanner.create(ref, strict, config).candidates(state), strict, config)
    assert feas.total_violation[result.index] == pytest.approx(feas.total_violation.min())
    assert np.all(np.isfinite(result.x_m)) and result.t_s.shape == (30,)


def test_soft_fallback_far_outside_the_track(planner, ref, vehicle):
    state = FrenetState(STRAIGHT_S_M, 50.0, 0.0, 40.0, 0.0, 0.0)
    result = planner.plan(state)
    assert result.fallback and result.counts.feasible == 0
    assert result.d_m[-1] < 40.0  # the least-violating candidate heads back towards the track


@pytest.mark.parametrize("evaluation", ["numpy", "fused"])
def test_fallback_relief_keeps_speed_before_a_narrowing(vehicle, evaluation):
    """Monza, 10 m before the Roggia chicane narrows to 1.8 m on the left, at d = 1.4 m: no candidate can get
    back into the corridor in time. Least violation alone picks one too slow to reach the narrowing (it
    stops in front of the cars behind); with the relief the cheapest drivable candidate near the least
    bounds violation keeps the speed."""
    monza = load_track("Monza")
    state = FrenetState(2130.0, 18.6, -4.0, 1.4, -0.5, 0.0)
    config = dataclasses.replace(load_planner_config(), evaluation=evaluation)
    strict = SamplingPlanner.create(monza, vehicle, dataclasses.replace(config, fallback_bounds_relief_m=0.0)).plan(state)
    relieved_planner = SamplingPlanner.create(monza, vehicle, dataclasses.replace(config, fallback_bounds_relief_m=0.5))
    relieved = relieved_planner.plan(state)
    assert strict.fallback and relieved.fallback and strict.counts.feasible == relieved.counts.feasible == 0
    assert strict.v_mps[-1] < 6.0 and relieved.v_mps[-1] > 15.0
    cands = relieved_planner.candidates(state)
    feas = check_feasibility(cands, vehicle, config)
    drivable = (feas.curvature_violation <= 0.0) & (feas.acceleration_violation <= 0.0)
    assert drivable[relieved.index]
    assert feas.bounds_violation_m[relieved.index] <= feas.bounds_violation_m[drivable].min() + 0.5
    assert feas.total_violation[strict.index] == pytest.approx(feas.total_violation.min())


def test_strategy_cost_of_the_choice_never_grows_with_w_strat(planner, ref):
    irp = IRP(ref.s_m.copy(), np.full(ref.n, 3.0))
    t_pred = np.arange(0.0, 3.05, 0.1)
    predictions = Predictions(t_pred, (STRAIGHT_S_M + 60.0 + 50.0 * t_pred)[None, :], np.full((1, t_pred.size), -1.0))
    state = FrenetState(STRAIGHT_S_M, 60.0, 0.0, -1.0, 0.0, 0.0)
    distances = [planner.plan(state, predictions, irp, w_strat=w).strategy_cost for w in (0.0, 1.0, 10.0, 100.0, 1e4)]
    assert all(b <= a + 1e-9 for a, b in zip(distances, distances[1:])), distances
    # With a dominant weight the choice is (nearly) the feasible candidate closest to the IRP.
    cands = planner.candidates(state)
    feasible = check_feasibility(cands, planner.vehicle, planner.config).feasible
    strategy = candidate_costs(cands, planner.config, ref.length_m, predictions, irp).strategy
    assert distances[-1] <= 1.01 * strategy[feasible].min()
    assert distances[-1] < 0.75 * distances[0]


def test_a_dominant_strategy_weight_does_not_pay_the_planner_to_slow_down(planner, ref):
    # J_strat's arc-length element is taken at the current speed, so covering less track is not cheaper
    irp = IRP(ref.s_m.copy(), np.full(ref.n, 3.0))
    state = FrenetState(STRAIGHT_S_M, 50.0, 0.0, 0.0, 0.0, 0.0)
    free = planner.plan(state, irp=irp, w_strat=0.0)
    guided = planner.plan(state, irp=irp, w_strat=1e6)
    assert guided.d_m[-1] > 2.0  # it does follow the IRP ...
    # ... at speed: with each candidate's own ds it braked towards a stop here. What is left (61 -> 40 m/s at
    # w_strat >= 100) comes from the race-line-relative set, whose d(s) depends on how far it gets.
    assert guided.v_mps[-1] > 0.6 * free.v_mps[-1]


def test_p_vel_below_one_lowers_the_chosen_speed(planner, ref):
    state = FrenetState(STRAIGHT_S_M, v_ref(ref, STRAIGHT_S_M), 0.0, 0.0, 0.0, 0.0)
    nominal = planner.plan(state, p_vel=1.0)
    slow = planner.plan(state, p_vel=0.85)
    assert slow.v_mps.mean() < nominal.v_mps.mean() - 2.0
    assert slow.v_mps[-1] < nominal.v_mps[-1]


def test_braking_trajectory_stops_on_the_current_offset(planner, ref, vehicle):
    state = FrenetState(STRAIGHT_S_M, 20.0, 0.0, 2.0, 0.0, 0.0)
    result = braking_trajectory(ref, vehicle, load_planner_config(), state)
    assert result.braking and result.fallback and result.index == -1
    assert np.all(np.diff(result.s_dot_mps) <= 1e-12) and result.s_dot_mps[-1] == 0.0
    np.testing.assert_allclose(result.d_m, 2.0, atol=1e-9)
    assert np.all(np.diff(result.s_m) >= -1e-12)


# -- inputs ---------------------------------------------------------------------------------------------
def test_opponent_predictions_wrap_at_the_lap_length(ref):
    length = ref.length_m
    t = np.array([0.0, 1.0, 2.0])
    s = np.mod(length - 30.0 + 40.0 * t, length)[None, :]
    s_at, d_at = opponents_at(Predictions(t, s, np.zeros((1, 3))), np.array([0.5, 1.5, 3.0]), length)
    np.testing.assert_allclose(s_at[0], length - 30.0 + 40.0 * np.array([0.5, 1.5, 3.0]))
    np.testing.assert_allclose(d_at, 0.0)


def test_irp_lookup_wraps_and_holds(ref):
    periodic = IRP(ref.s_m.copy(), np.sin(2 * np.pi * ref.s_m / ref.length_m))
    assert periodic.offset_at(np.array([ref.length_m + 100.0]), ref.length_m)[0] == pytest.approx(np.sin(2 * np.pi * 100.0 / ref.length_m), abs=1e-3)
    window = IRP(np.array([ref.length_m - 20.0, ref.length_m + 20.0]), np.array([1.0, 3.0]))
    np.testing.assert_allclose(window.offset_at(np.array([0.0, 10.0, 100.0, ref.length_m - 40.0]), ref.length_m), [2.0, 2.5, 3.0, 1.0])


def test_bad_input_raises_value_error(planner):
    with pytest.raises(ValueError):
        FrenetState(float("nan"), 10.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError):
        FrenetState(0.0, -3.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError):
        Predictions(np.arange(3.0), np.zeros((2, 3)), np.zeros((2, 4)))
    with pytest.raises(ValueError):
        Predictions(np.array([0.0, 0.0, 1.0]), np.zeros((1, 3)), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="strictly increasing"):  # shared stamps tested on one row, each row on its own
        Predictions(np.array([0.0, 1.0, 1.0]), np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="strictly increasing"):
        Predictions(np.array([[0.0, 1.0, 2.0], [0.0, 2.0, 1.0]]), np.zeros((2, 3)), np.zeros((2, 3)))
    assert Predictions(np.arange(3.0), np.zeros((0, 3)), np.zeros((0, 3))).n_opponents == 0
    with pytest.raises(ValueError, match="must be finite"):
        FrenetState(10**400, 10.0, 0.0, 0.0, 0.0, 0.0)  # an int too large for a float
    with pytest.raises(ValueError, match="must be finite"):
        FrenetState(0.0, 10.0, 0.0, np.float32("inf"), 0.0, 0.0)
    with pytest.raises(ValueError):
        IRP(np.array([0.0, 2.0, 1.0]), np.zeros(3))
    state = FrenetState(0.0, 10.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError):
        planner.plan(state, p_vel=0.0)
    with pytest.raises(ValueError):
        planner.plan(state, w_strat=float("nan"))


def test_config_file_holds_the_defaults_and_rejects_bad_keys(tmp_path):
    shipped = load_planner_config()
    assert shipped.n_candidates == 1200 and shipped.horizon_s == 3.0
    override = tmp_path / "mine.yaml"
    override.write_text("sampling_planner:\n  ros__parameters:\n    planner:\n      n_end_speeds: 20\n")
    assert load_planner_config(override) == shipped.replace(n_end_speeds=20)  # a subset laid over the shipped file
    bad = tmp_path / "planner.yaml"
    bad.write_text("sampling_planner:\n  ros__parameters:\n    planner:\n      n_end_speedz: 40\n")
    with pytest.raises(ConfigError, match="n_end_speedz"):
        load_planner_config(bad)
    bad.write_text("sampling_planner:\n  ros__parameters:\n    planner:\n      gg_shape: square\n")
    with pytest.raises(ConfigError, match="gg_shape"):
        load_planner_config(bad)
    bad.write_text("planner:\n  gg_shape: ellipse\n")
    with pytest.raises(ConfigError, match="sampling_planner: ros__parameters"):
        load_planner_config(bad)
    with pytest.raises(ConfigError):
        load_planner_config().replace(n_steps=1)
    small = load_planner_config().replace(track_relative_set=False, n_end_offsets=5, n_end_speeds=6)
    assert small.n_candidates == 30


@pytest.mark.parametrize("evaluation", ["fused", "numpy"])
def test_collision_horizon_chooses_a_candidate_clear_of_the_predicted_car(ref, vehicle, evaluation):
    """An IRP on the line of a slower car 20 m ahead pulls the published choice into it within 1.5 s; with
    collision_horizon_s = 1.5 the choice is the cheapest feasible candidate that stays a car length along or
    a car width across (plus the margin) from the prediction, and off (0) the choice is the published one."""
    from hybrid_planner_ros.planning.planner import predicted_contact

    off = dataclasses.replace(load_planner_config(), evaluation=evaluation, collision_horizon_s=0.0)
    on = dataclasses.replace(off, collision_horizon_s=1.5)
    state = FrenetState(STRAIGHT_S_M, 50.0, 0.0, 0.0, 0.0, 0.0)
    t_pred = np.arange(0.1, 3.05, 0.1)
    predictions = Predictions(t_pred, (STRAIGHT_S_M + 20.0 + 40.0 * t_pred)[None, :], np.full((1, t_pred.size), 1.0))
    irp = IRP(STRAIGHT_S_M + np.arange(0.0, 300.0, 2.0), np.full(150, 1.0))
    published = SamplingPlanner.create(ref, vehicle, off).plan(state, predictions, irp, 1.0, 1e4)
    chosen = SamplingPlanner.create(ref, vehicle, on).plan(state, predictions, irp, 1.0, 1e4)
    cands = SamplingPlanner.create(ref, vehicle, on).candidates(state)
    contact = predicted_contact(cands, predictions, ref.length_m, vehicle, on)
    assert contact[published.index] and not contact[chosen.index]
    assert not chosen.fallback and chosen.cost >= published.cost
    feasible = check_feasibility(cands, vehicle, on).feasible
    assert np.any(feasible & ~contact)
    # No opponent near: the same choice as the published planner.
    far = Predictions(t_pred, (STRAIGHT_S_M + 400.0 + 40.0 * t_pred)[None, :], np.zeros((1, t_pred.size)))
    assert SamplingPlanner.create(ref, vehicle, on).plan(state, far).index == SamplingPlanner.create(ref, vehicle, off).plan(state, far).index


def test_a_candidate_ending_exactly_on_the_shrunk_bound_passes_the_bounds_check_whatever_the_rounding():
    from hybrid_planner_ros.planning.feasibility import from_violations

    # The outermost end offsets lie on the shrunk bound, so their bounds value is 0 up to a few ulp either way.
    feas = from_violations(np.zeros(4), np.array([4.4e-15, -4.4e-15, 0.0, 1e-3]), np.zeros(4))
    assert feas.feasible.tolist() == [True, True, True, False]
    assert feas.bounds_violation_m.tolist() == [0.0, 0.0, 0.0, 1e-3]
    assert feas.counts.removed_bounds == 1


def test_the_contact_check_can_also_keep_clear_of_a_car_that_holds_its_place_on_the_track():
    """collision_hold_offset_m: in Monza's first chicane the race line sweeps across the track, so a car 4 m off
    it that holds its place on the track ends up elsewhere in the race-line frame; the alternative is the
    prediction plus the centre line's shift (a share of it below the offset, none on the line)."""
    from hybrid_planner_ros.planning.planner import track_hold_alternative

    monza = load_track("Monza")
    s = np.array([[905.0, 915.0, 925.0]] * 3)
    d = np.array([[-4.0] * 3, [0.0] * 3, [-1.0] * 3])
    alternative = track_hold_alternative(monza, s, d, 2.0)
    shift = monza.centre_offset(s[0]) - monza.centre_offset(s[0, :1])
    assert abs(shift[-1]) > 0.5  # the sweep is there
    np.testing.assert_allclose(alternative[0], -4.0 + shift)
    np.testing.assert_allclose(alternative[1], 0.0)
    np.testing.assert_allclose(alternative[2], -1.0 + 0.5 * shift)


def test_the_contact_check_can_also_keep_clear_of_a_car_turning_back_to_the_race_line(ref, vehicle):
    """collision_rejoin_time_s: a slow car 4 m off the line just ahead, predicted to stay there, lets the
    ego pass it on the line; as a car that turns back to the line (its offset falling with tau) it is in the
    way of those candidates, and the check then keeps the ego clear of both hypotheses."""
    from hybrid_planner_ros.planning.planner import predicted_contact, rejoin_alternative

    t = np.arange(0.1, 3.05, 0.1)
    d = np.array([[-4.0] * t.size, [0.0] * t.size])
    rejoin = rejoin_alternative(t, d, 1.0)
    np.testing.assert_allclose(rejoin[0], -4.0 * np.exp(-(t - 0.1)))
    np.testing.assert_allclose(rejoin[1], 0.0)
    state = FrenetState(STRAIGHT_S_M, 20.0, 0.0, 0.0, 0.0, 0.0)
    predictions = Predictions(t, (STRAIGHT_S_M + 12.0 + 5.0 * t)[None, :], np.full((1, t.size), -4.0))
    held = dataclasses.replace(load_planner_config(), collision_horizon_s=1.5, collision_heading_footprint=False)  # the rejoin hypothesis alone
    rejoining = dataclasses.replace(held, collision_rejoin_time_s=1.0)
    cands = SamplingPlanner.create(ref, vehicle, held).candidates(state)
    only_prediction = predicted_contact(cands, predictions, ref.length_m, vehicle, held)
    both = predicted_contact(cands, predictions, ref.length_m, vehicle, rejoining)
    assert np.all(both[only_prediction])  # the prediction is one of the hypotheses
    assert np.count_nonzero(both) > np.count_nonzero(only_prediction)
    published = SamplingPlanner.create(ref, vehicle, held).plan(state, predictions)
    careful = SamplingPlanner.create(ref, vehicle, rejoining).plan(state, predictions)
    assert both[published.index] and not both[careful.index]


def test_the_contact_check_can_also_keep_clear_of_a_car_braking_harder_than_predicted(ref, vehicle):
    """collision_brake_decel_mps2: a car 14 m ahead on the line, predicted at 25 m/s, is clear of an ego at 30
    m/s that holds its speed behind it over 1.5 s (7 m left); braking 4 m/s^2 harder it is 2.5 m ahead at 1.5 s,
    in the way. The braked car stops rather than reverses. Without the proximity cost (so that the check alone
    decides) the ego pulls out and accelerates past, in the braked car's way early on; with the hypothesis it
    picks a pass clear of both."""
    from hybrid_planner_ros.planning.planner import braking_alternative, predicted_contact

    t = np.arange(0.1, 3.05, 0.1)
    s = np.stack([100.0 + 25.0 * t, np.full(t.size, 50.0)])
    braked = braking_alternative(t, s, 4.0)
    np.testing.assert_allclose(braked[0, :20], (100.0 + 25.0 * t - 2.0 * (t - 0.1) ** 2)[:20])  # still moving up to 3 s
    assert np.all(np.diff(braked, axis=1) >= 0.0) and np.all(braked <= s)
    np.testing.assert_allclose(braked[1], 50.0)  # a standing car stays where it is
    stopping = braking_alternative(t, s[:1], 40.0)[0]
    assert stopping[-1] == stopping.max() and np.ptp(stopping[t > 0.8]) == 0.0  # stopped at 25 / 40 s, then held

    state = FrenetState(STRAIGHT_S_M, 30.0, 0.0, 0.0, 0.0, 0.0)
    predictions = Predictions(t, (STRAIGHT_S_M + 14.0 + 25.0 * t)[None, :], np.zeros((1, t.size)))
    held = dataclasses.replace(load_planner_config(), collision_horizon_s=1.5, collision_hold_offset_m=0.0, w_proximity=0.0)
    braking = dataclasses.replace(held, collision_brake_decel_mps2=4.0)
    cands = SamplingPlanner.create(ref, vehicle, held).candidates(state)
    only_prediction = predicted_contact(cands, predictions, ref.length_m, vehicle, held, ref)
    both = predicted_contact(cands, predictions, ref.length_m, vehicle, braking, ref)
    assert np.all(both[only_prediction]) and np.count_nonzero(both) > np.count_nonzero(only_prediction)
    np.testing.assert_array_equal(predicted_contact(cands, predictions, ref.length_m, vehicle, braking, ref, alternatives=False), only_prediction)
    published = SamplingPlanner.create(ref, vehicle, held).plan(state, predictions)
    careful = SamplingPlanner.create(ref, vehicle, braking).plan(state, predictions)
    assert both[published.index] and not both[careful.index]


def test_the_contact_check_can_turn_an_opponents_footprint_by_its_heading(ref, vehicle):
    """collision_heading_footprint: a slow car 2.7 m off the line, alongside the ego and turning across towards it
    at about 20 degrees (as in Monza's chicanes), is 2.7 m from the ego's centre line: clear of a race-line-aligned
    rectangle (a car width plus the margin, 2.2 m), but its turned rectangle reaches about 0.95 + 1.8 m across. Turned
    away from the ego at 20 degrees, its rear corner still swings out towards it: the ego holding the line
    alongside is then in contact with it. Straight on (no lateral motion) the two footprints are the same."""
    from hybrid_planner_ros.planning.planner import footprint_reach, predicted_contact

    t = np.arange(0.1, 3.05, 0.1)
    speed, heading = 7.0, np.radians(22.0)
    s = STRAIGHT_S_M + 2.0 + speed * np.cos(heading) * t
    d = -2.7 + speed * np.sin(heading) * (1.0 - np.exp(-t))  # turning across now, settling (the lateral model, tau 1 s)
    away = -2.7 - speed * np.sin(heading) * t  # turning away at 20 degrees: its corner still swings out towards the ego
    aligned = dataclasses.replace(load_planner_config(), collision_horizon_s=1.5, collision_hold_offset_m=0.0, collision_heading_footprint=False)
    turned = dataclasses.replace(aligned, collision_heading_footprint=True)
    along, across = footprint_reach(s[None, :], d[None, :], t, vehicle, turned)
    margin = turned.collision_margin_m
    turned_now = np.arctan2(np.sin(heading) * np.exp(-0.1), np.cos(heading))  # the heading at the first step
    reach_now = 0.5 * vehicle.width_m + 0.5 * vehicle.length_m * np.sin(turned_now) + 0.5 * vehicle.width_m * np.cos(turned_now) + margin
    assert across[0, 0] == pytest.approx(reach_now, rel=0.03) and across[0, 0] > 2.9
    assert across[0, -1] < vehicle.width_m + margin + 0.2  # nearly settled: nearly straight on again
    flat = np.full_like(t, STRAIGHT_S_M)
    np.testing.assert_allclose(
        np.stack(footprint_reach(flat[None, :] + 10 * t, np.zeros((1, t.size)), t, vehicle, turned)),
        np.stack(footprint_reach(flat[None, :], np.zeros((1, t.size)), t, vehicle, aligned)),
    )

    state = FrenetState(STRAIGHT_S_M, 14.0, 0.0, 0.0, 0.0, 0.0)
    predictions = Predictions(t, s[None, :], away[None, :])
    cands = SamplingPlanner.create(ref, vehicle, aligned).candidates(state)
    before = predicted_contact(cands, predictions, ref.length_m, vehicle, aligned)
    after = predicted_contact(cands, predictions, ref.length_m, vehicle, turned)
    assert np.all(after[before])  # the turned rectangle holds the aligned one
    early = cands.t_s <= 1.5
    holding_the_line = np.abs(cands.d_m.reshape(cands.n_candidates, -1)[:, early]).max(axis=1) < 0.3
    assert np.any(holding_the_line & after & ~before)


def test_the_contact_check_can_turn_the_egos_footprint_by_each_candidates_heading(ref, vehicle):
    """collision_ego_heading_footprint: a car alongside, 2.5 m off the line and so clear of an aligned rectangle
    (2.2 m), is reached by an ego candidate that turns towards it, its corner swinging out, and not by one that
    holds the line; the extra reach is L/2 |sin psi| + W/2 (cos psi - 1) at the candidate's heading."""
    from hybrid_planner_ros.planning.planner import ego_heading_reach, predicted_contact

    psi = np.radians([0.0, 10.0, -20.0])
    extra = ego_heading_reach(30.0 * np.sin(psi), 30.0 * np.cos(psi), vehicle.length_m, vehicle.width_m)
    np.testing.assert_allclose(extra, 0.5 * vehicle.length_m * np.abs(np.sin(psi)) + 0.5 * vehicle.width_m * (np.cos(psi) - 1.0), atol=1e-12)
    assert ego_heading_reach(np.zeros(1), np.zeros(1), vehicle.length_m, vehicle.width_m)[0] == 0.0

    t = np.arange(0.1, 3.05, 0.1)
    aligned = dataclasses.replace(load_planner_config(), collision_horizon_s=1.5, collision_hold_offset_m=0.0, collision_heading_footprint=False)
    turned = dataclasses.replace(aligned, collision_ego_heading_footprint=True)
    state = FrenetState(STRAIGHT_S_M, 20.0, 0.0, 0.0, 0.0, 0.0)
    predictions = Predictions(t, (STRAIGHT_S_M + 20.0 * t)[None, :], np.full((1, t.size), -2.5))
    cands = SamplingPlanner.create(ref, vehicle, aligned).candidates(state)
    before = predicted_contact(cands, predictions, ref.length_m, vehicle, aligned)
    after = predicted_contact(cands, predictions, ref.length_m, vehicle, turned)
    assert np.all(after[before])  # the turned rectangle holds the aligned one
    early = cands.t_s <= 1.5
    d_early = cands.d_m.reshape(cands.n_candidates, -1)[:, early]
    holding_the_line = np.abs(d_early).max(axis=1) < 0.05
    assert np.any(holding_the_line) and not np.any((after & ~before)[holding_the_line])
    assert np.any(after & ~before & (d_early.min(axis=1) < -0.05))  # a move towards the car, its corner first


def test_the_last_axis_gradient_is_numpys_gradient_bit_for_bit():
    """rates.gradient_along_last_axis, which the heading footprint and the IRP's heading use, against np.gradient
    on the check's own time grids, on uneven ones and on the IRP's arc-length grid, for stacked rows and one row."""
    from hybrid_planner_ros.rates import gradient_along_last_axis

    rng = np.random.default_rng(5)
    grids = [np.arange(16) * 0.1, np.arange(1, 16) * 0.1, np.linspace(0.0, 1.5, 16), np.cumsum(rng.uniform(0.05, 0.2, 12)), np.array([0.1, 0.2])]
    for t in grids:
        values = rng.normal(size=(2, 3, t.size)) * 50.0
        expected = np.gradient(values, t, axis=-1) if t.size > 2 else np.stack([np.gradient(v, t, axis=-1) for v in values])
        assert np.array_equal(gradient_along_last_axis(values, t), expected)
    irp_grid = 3499.9 + 2.0 * np.arange(201)  # s_ego + k spacing: steps equal to the last bit or not
    one_row = rng.normal(size=irp_grid.size)
    assert np.array_equal(gradient_along_last_axis(one_row, irp_grid), np.gradient(one_row, irp_grid))


def test_the_rejoin_hypothesis_can_be_kept_to_cars_far_below_the_race_lines_speed(ref, vehicle):
    """collision_rejoin_speed_ratio: only an opponent slower than ratio v_ref(s) is checked as turning back; a
    car off the line at racing speed keeps its prediction alone, and a ratio of 0 checks every opponent."""
    from hybrid_planner_ros.planning.planner import predicted_contact, slow_opponents

    t = np.arange(0.1, 3.05, 0.1)
    v_ref = float(ref.interp(ref.v_ref_mps, STRAIGHT_S_M + 12.0))
    slow_s = STRAIGHT_S_M + 7.0 + 0.2 * v_ref * t  # both closed on by the ego at 30 m/s
    fast_s = STRAIGHT_S_M + 7.0 + 0.35 * v_ref * t
    s = np.stack([slow_s, fast_s])
    np.testing.assert_array_equal(slow_opponents(ref, s, t, 0.3, ref.length_m), [True, False])
    np.testing.assert_array_equal(slow_opponents(ref, s, t, 0.0, ref.length_m), [True, True])
    np.testing.assert_array_equal(slow_opponents(None, s, t, 0.5, ref.length_m), [True, True])
    # across the lap's end the step is taken along the track, not back over the whole lap
    wrapped = np.mod(np.stack([ref.length_m - 1.0 + 0.2 * v_ref * t]), ref.length_m)
    np.testing.assert_array_equal(slow_opponents(ref, wrapped, t, 0.3, ref.length_m), [True])

    state = FrenetState(STRAIGHT_S_M, 30.0, 0.0, 0.0, 0.0, 0.0)
    rejoining = dataclasses.replace(load_planner_config(), collision_horizon_s=1.5, collision_hold_offset_m=0.0, collision_rejoin_time_s=1.0)
    cands = SamplingPlanner.create(ref, vehicle, rejoining).candidates(state)
    for speed_s, counted in ((slow_s, True), (fast_s, False)):
        predictions = Predictions(t, speed_s[None, :], np.full((1, t.size), -4.0))
        every = predicted_contact(cands, predictions, ref.length_m, vehicle, rejoining, ref)
        only_slow = predicted_contact(
            cands, predictions, ref.length_m, vehicle, dataclasses.replace(rejoining, collision_rejoin_speed_ratio=0.3), ref
        )
        alone = predicted_contact(cands, predictions, ref.length_m, vehicle, rejoining, ref, alternatives=False)
        assert np.count_nonzero(every) > np.count_nonzero(alone)  # the hypothesis matters in both cases
        np.testing.assert_array_equal(only_slow, every if counted else alone)


def test_a_car_moving_across_towards_a_candidate_reaches_further_with_the_closing_time(ref, vehicle):
    """collision_closing_time_s: a car alongside moving across at 1 m/s flags more candidates, those on the side
    it moves to, than with the setting off; the same car moving away flags the same ones as with it off."""
    from hybrid_planner_ros.planning.planner import predicted_contact

    t = np.arange(0.1, 3.05, 0.1)
    state = FrenetState(STRAIGHT_S_M, 30.0, 0.0, 0.0, 0.0, 0.0)
    plain = dataclasses.replace(load_planner_config(), collision_horizon_s=1.5, collision_hold_offset_m=0.0, collision_closing_time_s=0.0)
    closing = dataclasses.replace(plain, collision_closing_time_s=1.0)
    cands = SamplingPlanner.create(ref, vehicle, plain).candidates(state)
    s_opp = (STRAIGHT_S_M + 2.0 + 30.0 * t)[None, :]
    d_end = cands.d_m[..., -1].ravel()
    for rate, towards in ((1.0, True), (-1.0, False)):
        predictions = Predictions(t, s_opp, (-4.0 + rate * t)[None, :])
        off, on = (predicted_contact(cands, predictions, ref.length_m, vehicle, c, ref) for c in (plain, closing))
        assert not (off & ~on).any()  # the reach only grows
        if towards:
            added = on & ~off
            assert added.any() and (d_end[added] > -4.0).all()  # on the side the car moves to
        else:
            np.testing.assert_array_equal(on, off)


def test_with_none_clear_the_latest_contact_setting_takes_a_candidate_whose_first_contact_comes_last(ref, vehicle):
    """collision_latest_contact: three cars abreast 12 m ahead, 10 m/s slower, leave no candidate clear over 1.5 s
    (nor of the evasive pool; the braking pool, off here, brakes clear of them). Off, the plan takes the cheapest
    feasible candidate as if nothing were checked; on, the cheapest of those whose first predicted contact is the
    latest of the feasible ones."""
    from hybrid_planner_ros.planning.feasibility import check_feasibility
    from hybrid_planner_ros.planning.planner import first_contact_steps

    t = np.arange(0.1, 3.05, 0.1)
    state = FrenetState(STRAIGHT_S_M, 35.0, 0.0, 0.0, 0.0, 0.0)
    offsets = np.array([[-5.0], [0.0], [5.0]])
    predictions = Predictions(np.tile(t, (3, 1)), STRAIGHT_S_M + 12.0 + 25.0 * t + 0.0 * offsets, np.tile(offsets, (1, t.size)))
    shipped = dataclasses.replace(load_planner_config(), collision_horizon_s=1.5)
    latest = dataclasses.replace(shipped, evasive_brake_decel_mps2=0.0)
    blind = dataclasses.replace(latest, collision_latest_contact=False)
    assert latest.collision_latest_contact and latest.evasive_lateral_s > 0.0  # the shipped default: on, evasive pool on
    assert SamplingPlanner.create(ref, vehicle, shipped).plan(state, predictions).evasive  # the shipped braking pool has one clear
    cands = SamplingPlanner.create(ref, vehicle, blind).candidates(state)
    feasible = check_feasibility(cands, vehicle, blind).feasible
    steps, n_check = first_contact_steps(cands, predictions, ref.length_m, vehicle, blind, ref)
    assert feasible.any() and (steps < n_check).all()  # none clear
    assert len(set(steps[feasible])) > 1  # some meet the cars later than others
    off, on = (SamplingPlanner.create(ref, vehicle, c).plan(state, predictions) for c in (blind, latest))
    assert not off.evasive and not on.evasive
    assert feasible[on.index] and steps[on.index] == steps[feasible].max()
    assert steps[off.index] < steps[on.index]  # as if unchecked, the plan met the cars sooner
    # a pool with a clear candidate is planned the same with the setting on or off
    far = Predictions(np.tile(t, (3, 1)), STRAIGHT_S_M + 90.0 + 25.0 * t + 0.0 * offsets, np.tile(offsets, (1, t.size)))
    assert (first_contact_steps(cands, far, ref.length_m, vehicle, blind, ref)[0][feasible] == n_check).any()
    assert SamplingPlanner.create(ref, vehicle, blind).plan(state, far).index == SamplingPlanner.create(ref, vehicle, latest).plan(state, far).index


def test_with_the_prediction_fallback_a_pool_blocked_by_a_hypothesis_keeps_clear_of_the_prediction(ref, vehicle):
    """collision_prediction_fallback: a car 4 m off the line alongside, rejoining with tau = 0.2 s, leaves no
    candidate clear of both hypotheses. Without the fallback the check then finds none clear (and the plan takes
    any feasible candidate); with it the allowed ones are those clear of the prediction, and the choice is one."""
    from hybrid_planner_ros.planning.feasibility import check_feasibility
    from hybrid_planner_ros.planning.planner import predicted_contact

    t = np.arange(0.1, 3.05, 0.1)
    state = FrenetState(STRAIGHT_S_M, 20.0, 0.0, -1.5, 0.0, 0.0)
    predictions = Predictions(t, (STRAIGHT_S_M + 3.0 + 20.0 * t)[None, :], np.full((1, t.size), -4.0))
    rejoining = dataclasses.replace(load_planner_config(), collision_horizon_s=1.5, collision_hold_offset_m=0.0, collision_rejoin_time_s=0.2)
    fallback = dataclasses.replace(rejoining, collision_prediction_fallback=True)
    planner, careful = SamplingPlanner.create(ref, vehicle, rejoining), SamplingPlanner.create(ref, vehicle, fallback)
    cands = planner.candidates(state)
    feasible = check_feasibility(cands, vehicle, rejoining).feasible
    both = predicted_contact(cands, predictions, ref.length_m, vehicle, rejoining, ref)
    alone = predicted_contact(cands, predictions, ref.length_m, vehicle, rejoining, ref, alternatives=False)
    assert feasible.any() and both.all() and alone.any() and not alone[feasible].all()  # the hypothesis blocks every candidate
    assert not planner._clear_of_contact(cands, predictions, feasible).any()
    np.testing.assert_array_equal(careful._clear_of_contact(cands, predictions, feasible), feasible & ~alone)
    kept = careful.plan(state, predictions)
    assert feasible[kept.index] and not alone[kept.index] and not kept.fallback
    # off the extra hypotheses the setting changes nothing
    plain = dataclasses.replace(fallback, collision_rejoin_time_s=0.0)
    assert (
        SamplingPlanner.create(ref, vehicle, plain).plan(state, predictions).index
        == SamplingPlanner.create(ref, vehicle, dataclasses.replace(plain, collision_prediction_fallback=False)).plan(state, predictions).index
    )


def _slow_car_ahead(v_ego: float, v_opp: float, gap_m: float) -> tuple[FrenetState, Predictions]:
    """The ego on the race line at v_ego, a car gap_m ahead on the line at v_opp (both on the straight):
    too close to brake for and too close for a lateral move that takes the whole horizon."""
    t = np.arange(1, 31) * 0.1
    return FrenetState(STRAIGHT_S_M, v_ego, 0.0, 0.0, 0.0, 0.0), Predictions(t, (STRAIGHT_S_M + gap_m + v_opp * t)[None, :], np.zeros((1, t.size)))


def test_the_evasive_pool_reaches_its_offsets_at_t_e_and_holds_them(ref, vehicle):
    from hybrid_planner_ros.planning.candidates import evasive_candidates, generate_candidates

    config = dataclasses.replace(load_planner_config(), evasive_lateral_s=1.2, evaluation="numpy")
    planner = SamplingPlanner.create(ref, vehicle, config)
    state = FrenetState(STRAIGHT_S_M, 50.0, 0.0, 0.5, 1.0, -2.0)
    main = generate_candidates(planner.tables, vehicle, config, state)
    pool = evasive_candidates(planner.tables, config, state, main)
    assert pool.grid_shape == (1, config.n_end_offsets, config.n_end_speeds)
    np.testing.assert_array_equal(pool.s_m, main.s_m)  # the same longitudinal profiles and end offsets
    np.testing.assert_array_equal(pool.end_offsets_m, main.end_offsets_m)
    after = pool.t_s > 1.2 + 1e-9
    d = pool.d_m[0]
    np.testing.assert_allclose(d[..., after], np.broadcast_to(pool.end_offsets_m[..., None], d[..., after].shape), atol=1e-9)
    np.testing.assert_allclose(pool.d_dot_mps[0][..., after], 0.0, atol=1e-9)
    np.testing.assert_allclose(pool.d_ddot_mps2[0][..., after], 0.0, atol=1e-9)
    # before T_e it is the quintic of the start state: d(dt) close to d0 + d_dot0 dt + d_ddot0 dt^2 / 2
    np.testing.assert_allclose(d[..., 0], 0.5 + 0.1 - 0.01, atol=0.05)
    assert np.abs(d[..., 5] - pool.end_offsets_m).max() > 1.0  # still moving at 0.6 s
    off = dataclasses.replace(config, evasive_lateral_s=0.0)
    with pytest.raises(ValueError, match="evasive_lateral_s"):
        evasive_candidates(SamplingPlanner.create(ref, vehicle, off).tables, off, state, main)


@pytest.mark.parametrize("evaluation", ["fused", "numpy"])
@pytest.mark.parametrize("case", [(50.0, 20.0, 25.0), (60.0, 30.0, 35.0)])
def test_with_no_candidate_clear_the_evasive_pool_swerves_around_a_slow_car(ref, vehicle, evaluation, case):
    from hybrid_planner_ros.planning.planner import predicted_contact

    state, predictions = _slow_car_ahead(*case)
    config = dataclasses.replace(load_planner_config(), evaluation=evaluation, evasive_lateral_s=0.0, evasive_brake_decel_mps2=0.0)
    evasive_config = dataclasses.replace(config, evasive_lateral_s=1.2)
    planner, evasive_planner = SamplingPlanner.create(ref, vehicle, config), SamplingPlanner.create(ref, vehicle, evasive_config)
    cands = planner.candidates(state)
    contact = predicted_contact(cands, predictions, ref.length_m, vehicle, config, ref)
    assert (contact | ~check_feasibility(cands, vehicle, config).feasible).all()  # no feasible candidate of the main pool keeps clear
    plain, swerved = planner.plan(state, predictions), evasive_planner.plan(state, predictions)
    assert not plain.evasive and swerved.evasive and not swerved.fallback
    assert swerved.index >= cands.n_candidates
    # the swerve keeps the check's distance (a car width plus the margin) from the slow car wherever it is
    # alongside within the check's horizon; the main pool's choice does not
    across_m = CAR_WIDTH_M + config.collision_margin_m
    alongside = (np.abs(swerved.s_m - predictions.s_m[0]) < CAR_LENGTH_M) & (swerved.t_s <= config.collision_horizon_s)
    assert alongside.any() and np.abs(swerved.d_m[alongside]).min() > across_m
    assert np.abs(plain.d_m[np.abs(plain.s_m - predictions.s_m[0]) < CAR_LENGTH_M]).min() < across_m
    # the trajectory starts from the state and drives within the limits the checks hold
    assert abs(swerved.d_m[0]) < 0.5 and np.all(np.abs(swerved.ay_mps2) < 25.0)


def test_the_evasive_pool_changes_nothing_while_a_candidate_keeps_clear(ref, vehicle):
    """Off the blocked case the plan is the same bits with and without the evasive pool: a far car, none, and one
    the main pool already passes."""
    config = load_planner_config()
    plain = SamplingPlanner.create(ref, vehicle, dataclasses.replace(config, evasive_lateral_s=0.0))
    evasive = SamplingPlanner.create(ref, vehicle, dataclasses.replace(config, evasive_lateral_s=1.2))
    far_state, far = _slow_car_ahead(50.0, 45.0, 200.0)
    near_state, near = _slow_car_ahead(40.0, 38.0, 30.0)
    for state, predictions in ((far_state, far), (far_state, None), (near_state, near)):
        a, b = plain.plan(state, predictions), evasive.plan(state, predictions)
        assert a.index == b.index and not b.evasive
        np.testing.assert_array_equal(a.d_m, b.d_m)
        np.testing.assert_array_equal(a.s_m, b.s_m)


def test_the_braking_profiles_brake_at_once_then_hold_their_speed():
    from hybrid_planner_ros.planning.candidates import braking_profiles

    t = np.arange(0.0, 3.0001, 0.001)
    s, v, a = braking_profiles(t, 100.0, 45.0, 1.0, np.array([17.2, 8.6, 17.2]), np.array([28.0, 28.0, 0.0]), 100.0)
    assert np.all(a >= -17.2 - 1e-12) and a[0, 500] == -17.2 and a[1, 500] == -8.6  # the brake built up within 0.2 s
    np.testing.assert_allclose(v[0, -1], 28.0) and np.testing.assert_allclose(a[0, -1], 0.0)  # held from where it got there
    assert v[1, 1400] > v[0, 1400] and v[2].min() >= 0.0 and np.all(np.diff(s, axis=1) >= 0.0)  # no reversing
    np.testing.assert_allclose(np.gradient(s, t, axis=1)[:, 1:-1], v[:, 1:-1], atol=2e-3)  # s, s_dot, s_ddot of one motion
    inside = (np.abs(np.diff(a, axis=1)) < 0.5)[:, :-1] & (np.abs(np.diff(a, axis=1)) < 0.5)[:, 1:]
    np.testing.assert_allclose(np.gradient(v, t, axis=1)[:, 1:-1][inside], a[:, 1:-1][inside], atol=0.03)  # 0.025 at the fall's kink
    # a quartic to the same end speed at the horizon has shed far less by 1.4 s
    quartic_loss = (45.0 - 28.0) * (3 * (1.4 / 3.0) ** 2 - 2 * (1.4 / 3.0) ** 3)
    assert 45.0 - v[0, 1400] > 16.0 > quartic_loss + 8.0


@pytest.mark.parametrize("evaluation", ["fused", "numpy"])
def test_with_neither_pool_clear_the_braking_pool_stops_behind_a_slow_car_that_cannot_be_passed(ref, vehicle, evaluation):
    """A car 15 m ahead at 25 m/s, the ego at 40 m/s, and a second car beside it on either side (no room to
    swerve): the main and the evasive pool have no feasible candidate that keeps clear; the braking pool has,
    and its plan keeps the check's car length behind the slow car within the check's horizon."""
    from hybrid_planner_ros.planning.planner import predicted_contact

    t = np.arange(1, 31) * 0.1
    state = FrenetState(STRAIGHT_S_M, 40.0, 0.0, 0.0, 0.0, 0.0)
    ahead = STRAIGHT_S_M + 15.0 + 25.0 * t
    beside = STRAIGHT_S_M + 40.0 * t
    predictions = Predictions(
        np.tile(t, (3, 1)), np.vstack([ahead, beside, beside]), np.vstack([np.zeros(t.size), np.full(t.size, 3.0), np.full(t.size, -3.0)])
    )
    config = dataclasses.replace(load_planner_config(), evaluation=evaluation, evasive_lateral_s=1.2, evasive_brake_decel_mps2=0.0)
    braking_config = dataclasses.replace(config, evasive_brake_decel_mps2=17.0)
    planner, braking_planner = SamplingPlanner.create(ref, vehicle, config), SamplingPlanner.create(ref, vehicle, braking_config)
    cands = planner.candidates(state)
    feasible = check_feasibility(cands, vehicle, config).feasible
    assert feasible.any() and not planner._clear_of_contact(cands, predictions, feasible).any()
    plain, braked = planner.plan(state, predictions), braking_planner.plan(state, predictions)
    assert not plain.evasive and braked.evasive and not braked.fallback
    assert braked.index >= cands.n_candidates + cands.n_candidates // config.n_sets  # counted on past the main and the evasive pool
    within = braked.t_s <= config.collision_horizon_s + 1e-9
    gap = ahead[within] - braked.s_m[within]
    assert gap.min() > CAR_LENGTH_M + config.collision_margin_m and (ahead[within] - plain.s_m[within]).min() < CAR_LENGTH_M
    assert braked.ax_mps2[0] < -5.0 and np.all(np.abs(braked.d_m[within]) < 1.5)
    assert predicted_contact(cands, predictions, ref.length_m, vehicle, config, ref)[feasible].all()


def test_in_a_bend_the_braking_pool_keeps_the_levels_the_gg_allows(ref, vehicle):
    """Yas Marina at s = 745 m (a bend, kappa -0.0043 1/m) at the race line's 51 m/s: the gg check removes every
    profile that brakes at the whole 17 m/s^2 and almost every one at 0.9 of it, and keeps some at each lower
    level of the ladder, the hardest braking the bend allows (with half and all alone, half would be the hardest left)."""
    from hybrid_planner_ros.planning.candidates import BRAKE_LEVELS, braking_candidates, generate_candidates

    config = dataclasses.replace(load_planner_config(), evasive_brake_decel_mps2=17.0, evaluation="numpy")
    planner = SamplingPlanner.create(ref, vehicle, config)
    state = FrenetState(745.0, 51.0, 0.0, 0.0, 0.0, 0.0)
    pool = braking_candidates(planner.tables, config, state, generate_candidates(planner.tables, vehicle, config, state))
    assert pool is not None
    feasible = check_feasibility(pool, vehicle, config).feasible.reshape(pool.grid_shape)
    per_level = feasible.reshape(*pool.grid_shape[:2], len(BRAKE_LEVELS), -1).sum(axis=(0, 1, 3))
    assert BRAKE_LEVELS[-2:] == (0.9, 1.0) and per_level[-1] == 0 and per_level[-2] <= 2
    assert np.all(per_level[:5] > 0) and per_level[3] > 10  # 0.7 of 17 = 11.9 m/s^2 kept, well above half
    # the profiles brake at their level after the fall: at 0.7, -11.9 m/s^2 from 0.2 s on
    n_hold = pool.grid_shape[2] // len(BRAKE_LEVELS)
    np.testing.assert_allclose(pool.s_ddot_mps2[3 * n_hold, 2:5], -0.7 * 17.0)


def test_the_braking_pool_changes_nothing_while_a_candidate_keeps_clear(ref, vehicle):
    config = load_planner_config()
    plain = SamplingPlanner.create(ref, vehicle, dataclasses.replace(config, evasive_brake_decel_mps2=0.0))
    braking = SamplingPlanner.create(ref, vehicle, dataclasses.replace(config, evasive_brake_decel_mps2=17.0))
    far_state, far = _slow_car_ahead(50.0, 45.0, 200.0)
    near_state, near = _slow_car_ahead(40.0, 38.0, 30.0)
    swerve_state, swerve = _slow_car_ahead(50.0, 20.0, 25.0)  # the evasive pool has a clear candidate
    for state, predictions in ((far_state, far), (far_state, None), (near_state, near), (swerve_state, swerve)):
        a, b = plain.plan(state, predictions), braking.plan(state, predictions)
        assert a.index == b.index and a.evasive == b.evasive
        np.testing.assert_array_equal(a.d_m, b.d_m)
        np.testing.assert_array_equal(a.s_m, b.s_m)


def _too_fast_for_the_bend(gap_m: float, v_opp: float) -> tuple[FrenetState, Predictions]:
    """Yas Marina before the bend at s = 745 m at 66 m/s (its race line: 51 m/s), so no candidate is feasible, and
    a car gap_m ahead on the line at v_opp."""
    t = np.arange(1, 31) * 0.1
    return FrenetState(700.0, 66.0, 0.0, 0.0, 0.0, 0.0), Predictions(t, (700.0 + gap_m + v_opp * t)[None, :], np.zeros((1, t.size)))


@pytest.mark.parametrize("evaluation", ["fused", "numpy"])
def test_with_nothing_feasible_the_fallback_keeping_clear_brakes_at_once_behind_the_car_ahead(ref, vehicle, evaluation):
    """The fallback's least violating candidate brakes as the quartics do, late, and meets the car 25 m ahead at
    45 m/s; with fallback_keep_clear the choice is a braking-pool candidate that keeps the check's car length
    behind it (still a fallback: a little over the limits)."""
    from hybrid_planner_ros.planning.planner import predicted_contact

    state, predictions = _too_fast_for_the_bend(25.0, 45.0)
    config = dataclasses.replace(load_planner_config(), evaluation=evaluation, fallback_keep_clear=False)
    planner = SamplingPlanner.create(ref, vehicle, config)
    keeping = SamplingPlanner.create(ref, vehicle, dataclasses.replace(config, fallback_keep_clear=True))
    plain, kept = planner.plan(state, predictions), keeping.plan(state, predictions)
    assert plain.fallback and kept.fallback and plain.counts.feasible == kept.counts.feasible == 0
    cands = planner.candidates(state)
    assert predicted_contact(cands, predictions, ref.length_m, vehicle, config, ref)[plain.index]
    assert kept.evasive and kept.index >= cands.n_candidates + cands.n_candidates // config.n_sets  # past the main and the evasive pool
    within = kept.t_s <= config.collision_horizon_s + 1e-9
    ahead = predictions.s_m[0]
    assert (ahead - kept.s_m)[within].min() > CAR_LENGTH_M + config.collision_margin_m > (ahead - plain.s_m)[within].min()
    assert kept.ax_mps2[0] < -8.0 < -3.0 < plain.ax_mps2[0]


def test_the_fallback_keeping_clear_changes_nothing_where_the_fallback_keeps_clear(ref, vehicle):
    """Nothing feasible, and no car or one far ahead: the same plan, bit for bit, with and without the setting; and
    with a feasible candidate it never acts."""
    config = dataclasses.replace(load_planner_config(), fallback_keep_clear=False)
    plain = SamplingPlanner.create(ref, vehicle, config)
    keeping = SamplingPlanner.create(ref, vehicle, dataclasses.replace(config, fallback_keep_clear=True))
    state, far = _too_fast_for_the_bend(300.0, 60.0)
    near_state, near = _slow_car_ahead(40.0, 38.0, 30.0)
    for state, predictions in ((state, far), (state, None), (near_state, near)):
        a, b = plain.plan(state, predictions), keeping.plan(state, predictions)
        assert a.index == b.index and a.fallback == b.fallback == (state is not near_state) and a.evasive == b.evasive
        np.testing.assert_array_equal(a.d_m, b.d_m)
        np.testing.assert_array_equal(a.s_m, b.s_m)


def test_an_evasive_time_not_below_the_horizon_is_refused():
    with pytest.raises(ConfigError, match="evasive_lateral_s"):
        dataclasses.replace(load_planner_config(), evasive_lateral_s=3.0)


def test_even_spread_is_linspace():
    """candidates._even_spread gives np.linspace's bits: equal ends, a zero step (denormal spread), 0 and 1 values."""
    from hybrid_planner_ros.planning.candidates import _even_spread

    rng = np.random.default_rng(3)
    for _ in range(2000):
        start = float(rng.uniform(0.0, 30.0))
        stop = start + float(rng.choice([0.0, 1e-310, rng.uniform(0.0, 100.0)]))
        out = np.empty(int(rng.integers(0, 40)))
        _even_spread(start, stop, out)
        np.testing.assert_array_equal(out, np.linspace(start, stop, out.size))


@pytest.mark.parametrize("track", ["YasMarina", "Monza"])
def test_the_compiled_lateral_setup_is_the_numpy_one(track):
    """candidates.lateral_setup against end_offsets, quintic_coefficients and the shift's numpy expressions (the
    reference), bit for bit, signs of zero included: random states of each track, the lateral horizon and the
    evasive one, and a corridor squeezed to nothing (the spread's middle)."""
    from hybrid_planner_ros.planning.candidates import COLUMNS, PlannerTables, end_offsets, lateral_setup
    from hybrid_planner_ros.planning.polynomials import quintic_coefficients

    ref, vehicle, config = load_track(track), load_vehicle(), load_planner_config()
    tables = PlannerTables.build(ref, vehicle, config)
    col = {name: i for i, name in enumerate(COLUMNS)}
    rng = np.random.default_rng(8)
    for case in range(60):
        s0 = rng.uniform(0.0, ref.length_m)
        s_dot = rng.uniform(5.0, 80.0) + rng.normal(0.0, 2.0, (40, 1)) * np.arange(1, 31)[None, :] * 0.1
        s = s0 + np.cumsum(s_dot * 0.1, axis=1)
        s_ddot = rng.normal(0.0, 5.0, s.shape)
        ref_at = tables.lookup_grid(s)
        if case % 10 == 9:
            ref_at[:, -1, col["w_left"]] = ref_at[:, -1, col["w_right"]] = 0.5  # narrower than the car: the middle
        state = FrenetState(s0, float(s_dot[0, 0]), 0.0, rng.uniform(-4.0, 4.0), rng.normal(0.0, 2.0), rng.choice([0.0, -0.0, rng.normal(0.0, 3.0)]))
        lateral_T = config.horizon_s if case % 2 else config.evasive_lateral_s
        offsets = end_offsets(ref_at[:, -1, col["w_left"]], ref_at[:, -1, col["w_right"]], tables.half_width_m, config.n_end_offsets)
        centre, dcentre, ddcentre = ref_at[..., col["centre"]], ref_at[..., col["dcentre"]], ref_at[..., col["ddcentre"]]
        expected = (
            offsets,
            quintic_coefficients(state.d_m, state.d_dot_mps, state.d_ddot_mps2, offsets, lateral_T),
            centre - centre[:, -1:],
            dcentre * s_dot,
            ddcentre * s_dot * s_dot + dcentre * s_ddot,
        )
        for ours, theirs in zip(lateral_setup(ref_at, s_dot, s_ddot, tables.half_width_m, config.n_end_offsets, state, lateral_T), expected):
            assert np.array_equal(ours, theirs) and np.array_equal(np.signbit(ours), np.signbit(theirs))
