"""Opponent prediction: constant speed and offset in the Frenet frame, the race-line speed model, conversions."""

from dataclasses import replace

import numpy as np
import pytest

from hybrid_planner_ros.planning.types import Predictions
from hybrid_planner_ros.prediction import SpeedModel, load_prediction_config, predict_opponents, predictions_for_agent


CONSTANT = replace(load_prediction_config(), speed_model=SpeedModel.CONSTANT)


def test_default_is_the_raceline_speed_model():
    assert load_prediction_config().speed_model is SpeedModel.RACELINE


def test_constant_speed_matches_hand_values(ref):
    pred = predict_opponents(ref, [100.0, 2000.0], [1.5, -2.0], [20.0, 50.0], CONSTANT)
    assert pred.t_s.shape == (30,)
    np.testing.assert_allclose(pred.t_s[[0, 9, 29]], [0.1, 1.0, 3.0])
    assert pred.s_m.shape == pred.d_m.shape == pred.x_m.shape == pred.v_mps.shape == (2, 30)
    np.testing.assert_allclose(pred.s_m[0, [0, 9, 29]], [102.0, 120.0, 160.0])
    np.testing.assert_allclose(pred.s_m[1, [0, 9, 29]], [2005.0, 2050.0, 2150.0])
    np.testing.assert_allclose(pred.d_m[0], 1.5)
    np.testing.assert_allclose(pred.d_m[1], -2.0)
    np.testing.assert_allclose(pred.s_dot_mps, [[20.0] * 30, [50.0] * 30])
    x, y = ref.to_cartesian(np.array([120.0]), np.array([1.5]))
    np.testing.assert_allclose([pred.x_m[0, 9], pred.y_m[0, 9]], [x[0], y[0]])
    kappa = ref.interp(ref.kappa_1pm, np.array([160.0]))[0]
    assert pred.v_mps[0, 29] == pytest.approx(20.0 * (1.0 - kappa * 1.5))


def test_wraps_at_the_lap_length(ref):
    length = ref.length_m
    pred = predict_opponents(
        ref, [length - 10.0], [0.0], [20.0], replace(load_prediction_config(), speed_model=SpeedModel.CONSTANT, include_start=True)
    )
    assert pred.t_s[0] == 0.0 and pred.t_s.size == 31
    np.testing.assert_allclose(pred.s_m[0, [0, 2, 10, 30]], [length - 10.0, length - 6.0, 10.0, 50.0], atol=1e-9)
    assert np.all((pred.s_m >= 0.0) & (pred.s_m < length))
    # the planner's Predictions unwraps it: the positions stay continuous
    predictions = pred.to_predictions()
    assert isinstance(predictions, Predictions) and predictions.s_m.shape == (1, 31)


def test_raceline_model_follows_the_speed_profile(ref):
    s0 = np.array([1300.0, 2600.0])
    v_ref0 = ref.interp(ref.v_ref_mps, s0)
    cfg = replace(load_prediction_config(), speed_model=SpeedModel.RACELINE, substeps=8)
    pred = predict_opponents(ref, s0, [0.0, 0.0], 0.8 * v_ref0, cfg)
    np.testing.assert_allclose(pred.s_dot_mps, 0.8 * ref.interp(ref.v_ref_mps, pred.s_m), rtol=1e-9)
    # against a fine explicit Euler integration of ds/dt = 0.8 v_ref(s)
    s = s0.copy()
    h = 1e-3
    for _ in range(3000):
        s = s + h * 0.8 * ref.interp(ref.v_ref_mps, s)
    np.testing.assert_allclose(pred.s_m[:, -1], np.mod(s, ref.length_m), atol=0.2)
    constant = predict_opponents(ref, s0, [0.0, 0.0], 0.8 * v_ref0, CONSTANT)
    assert not np.allclose(constant.s_m, pred.s_m)  # the profile matters (braking / accelerating zones)


def test_lateral_model_moves_then_settles_with_its_time_constant(ref):
    tau = 0.8
    config = replace(CONSTANT, lateral_time_constant_s=tau)
    s0 = np.array([100.0, 1300.0])
    pred = predict_opponents(ref, s0, [0.0, -0.5], [30.0, 20.0], config, d_dot_mps=[0.5, -0.4])
    t = pred.t_s
    np.testing.assert_allclose(pred.d_m[0], 0.5 * tau * (1.0 - np.exp(-t / tau)), atol=1e-12)
    np.testing.assert_allclose(pred.d_m[1], -0.5 - 0.4 * tau * (1.0 - np.exp(-t / tau)), atol=1e-12)
    assert abs(pred.d_m[0, -1] - 0.5 * tau) < 0.05  # the move dies out: no drift across the track
    np.testing.assert_allclose(pred.s_m[0], 100.0 + 30.0 * t)  # s(t) is the speed model's, unchanged
    along = 30.0 * (1.0 - ref.interp(ref.kappa_1pm, pred.s_m[0]) * pred.d_m[0])
    np.testing.assert_allclose(pred.v_mps[0], np.hypot(along, 0.5 * np.exp(-t / tau)))


def test_lateral_model_stays_between_the_edges(ref):
    s0 = np.array([100.0])
    left = ref.interp(ref.w_left_m, s0)[0]
    config = replace(CONSTANT, lateral_time_constant_s=2.0)
    pred = predict_opponents(ref, s0, [left - 0.5], [0.0], config, d_dot_mps=[3.0])
    assert pred.d_m.max() == pytest.approx(left)
    assert pred.d_m[0, 0] > left - 0.5
    outside = predict_opponents(ref, s0, [left + 1.0], [0.0], config, d_dot_mps=[1.0])
    np.testing.assert_allclose(outside.d_m, left + 1.0)  # beyond an edge: no further out than it is


def test_track_bounds_turn_a_car_back_where_the_track_narrows_around_the_race_line(monza):
    """Monza's first chicane: at s = 900 m the track reaches 7 m right of the race line, at 932 m 1.55 m. A
    car 3.5 m right of the line holding that offset would be predicted 2 m off the track; with lateral_bounds
    'track' it stays edge_clearance_m inside the right edge, as a car there must."""
    config = replace(CONSTANT, lateral_time_constant_s=1.0, lateral_bounds="track", edge_clearance_m=0.95)
    pred = predict_opponents(monza, [900.0], [-3.5], [12.0], config)  # 36 m in 3 s: through s = 932
    right = -monza.interp(monza.w_right_m, pred.s_m[0]) + 0.95
    np.testing.assert_allclose(pred.d_m[0], np.maximum(-3.5, right))
    assert pred.d_m[0, -1] > -1.0
    edges = predict_opponents(monza, [900.0], [-3.5], [12.0], replace(config, lateral_bounds="edges"))
    np.testing.assert_allclose(edges.d_m, -3.5)  # the 'edges' rule (second study) holds it off the track
    # A car already 0.5 m beyond the clearance keeps that excess, no more.
    w_r0 = float(monza.interp(monza.w_right_m, np.array([900.0]))[0])
    beyond = predict_opponents(monza, [900.0], [-(w_r0 - 0.95) - 0.5], [12.0], config)
    np.testing.assert_allclose(beyond.d_m[0], np.maximum(-(w_r0 - 0.95) - 0.5, right - 0.5))


def test_a_car_off_the_race_line_holds_its_place_on_the_track(monza):
    """track_hold_offset_m: through Monza's first chicane the race line sweeps right across the track; a car
    4 m right of it (>= the 2 m offset) keeps its place on the track, so its offset from the line rises by
    the centre line's shift; a car on the line follows the line (d stays 0); half as far off, half the shift."""
    config = replace(CONSTANT, lateral_time_constant_s=1.0, track_hold_offset_m=2.0)
    s0 = np.array([905.0, 905.0, 905.0])
    pred = predict_opponents(monza, s0, [-4.0, 0.0, -1.0], [10.0, 10.0, 10.0], config)
    centre = 0.5 * (monza.interp(monza.w_left_m, pred.s_m) - monza.interp(monza.w_right_m, pred.s_m))
    c0 = 0.5 * (monza.interp(monza.w_left_m, s0) - monza.interp(monza.w_right_m, s0))
    shift = centre - c0[:, None]
    edges = np.minimum(-monza.interp(monza.w_right_m, pred.s_m[0]), -4.0), np.maximum(monza.interp(monza.w_left_m, pred.s_m[0]), -4.0)
    np.testing.assert_allclose(pred.d_m[0], np.clip(-4.0 + shift[0], *edges))
    assert pred.d_m[0, -1] > -1.0  # 30 m on it is back near the race line's offset, still in its place on the track
    np.testing.assert_allclose(pred.d_m[1], 0.0)
    np.testing.assert_allclose(pred.d_m[2], -1.0 + 0.5 * shift[2], atol=1e-12)
    off = predict_opponents(monza, s0, [-4.0, 0.0, -1.0], [10.0, 10.0, 10.0], replace(config, track_hold_offset_m=0.0))
    np.testing.assert_allclose(off.d_m[0], -4.0)


def test_held_offset_ignores_the_lateral_speed(ref):
    held = replace(CONSTANT, lateral_time_constant_s=0.0)
    moving = predict_opponents(ref, [500.0], [1.0], [25.0], held, d_dot_mps=[2.0])
    still = predict_opponents(ref, [500.0], [1.0], [25.0], held)
    for name in ("s_m", "d_m", "x_m", "y_m", "v_mps"):
        np.testing.assert_array_equal(getattr(moving, name), getattr(still, name))
    np.testing.assert_allclose(moving.d_m, 1.0)


def test_predictions_for_agent_excludes_itself(ref):
    pred = predict_opponents(ref, [10.0, 20.0, 30.0], [0.0, 1.0, 2.0], [30.0, 30.0, 30.0])
    others = predictions_for_agent(pred, 1)
    assert others.n_opponents == 2
    np.testing.assert_allclose(others.d_m[:, 0], [0.0, 2.0])
    assert predictions_for_agent(predict_opponents(ref, [10.0], [0.0], [3.0]), 0).n_opponents == 0
    with pytest.raises(ValueError):
        predictions_for_agent(pred, 3)


def test_negative_speed_is_floored(ref):
    pred = predict_opponents(ref, [500.0], [0.0], [-5.0])
    np.testing.assert_allclose(pred.s_m, 500.0)


@pytest.mark.parametrize(
    "args",
    [([1.0, 2.0], [0.0], [1.0, 1.0]), ([np.nan], [0.0], [1.0]), ([[1.0]], [[0.0]], [[1.0]])],
)
def test_bad_input_raises(ref, args):
    with pytest.raises(ValueError):
        predict_opponents(ref, *args)


def test_bad_config_raises():
    with pytest.raises(ValueError):
        replace(load_prediction_config(), n_steps=0)
    with pytest.raises(ValueError):
        replace(load_prediction_config(), speed_model="ballistic")
    assert replace(load_prediction_config(), speed_model="raceline").speed_model is SpeedModel.RACELINE


def _raceline_steps_numpy(ref, s0, ratio, config):
    """The RACELINE model's RK2 loop written with Reference.interp, the reference for the compiled one."""
    h = config.dt_s / config.substeps
    current, s, s_dot = s0.copy(), [], []
    for _ in range(config.n_steps):
        for _ in range(config.substeps):
            mid = current + 0.5 * h * ratio * ref.interp(ref.v_ref_mps, current)
            current = current + h * ratio * ref.interp(ref.v_ref_mps, mid)
        s.append(current)
        s_dot.append(ratio * ref.interp(ref.v_ref_mps, current))
    return np.stack(s, axis=1), np.stack(s_dot, axis=1)


@pytest.mark.parametrize("track", ["YasMarina", "Monza"])
def test_compiled_raceline_model_equals_the_numpy_loop_bit_for_bit(track):
    from hybrid_planner_ros.sim import cached_reference

    ref = cached_reference(track)
    rng = np.random.default_rng(3)
    for k in range(60):
        n = int(rng.integers(1, 5))
        s0, d0, v0 = rng.uniform(-100.0, 1.5 * ref.length_m, n), rng.uniform(-4.0, 4.0, n), rng.uniform(0.0, 90.0, n)
        config = replace(load_prediction_config(), substeps=int(rng.integers(1, 6)), include_start=bool(k % 2))
        prediction = predict_opponents(ref, s0, d0, v0, config)
        ratio = v0 / np.maximum(ref.interp(ref.v_ref_mps, s0), config.min_v_ref_mps)
        s, s_dot = _raceline_steps_numpy(ref, s0, ratio, config)
        first = 1 if config.include_start else 0
        np.testing.assert_array_equal(prediction.s_m[:, first:], np.mod(s, ref.length_m))
        np.testing.assert_array_equal(prediction.s_dot_mps[:, first:], s_dot)


def test_a_speed_ratio_that_relaxes_moves_a_slow_car_towards_the_race_line_speed(ref):
    """speed_ratio_time_constant_s: r(t) = 1 + (r0 - 1) exp(-t / tau); a car at half the race line's speed is
    predicted further on than with its ratio held, its end speed between the two ratios' speeds as the
    formula says, and a long tau (100 s) is close to the held ratio."""
    s0 = np.array([1300.0])
    v0 = 0.5 * ref.interp(ref.v_ref_mps, s0)
    base = replace(load_prediction_config(), speed_model=SpeedModel.RACELINE, substeps=8)
    held = predict_opponents(ref, s0, [0.0], v0, base)
    relaxing = predict_opponents(ref, s0, [0.0], v0, replace(base, speed_ratio_time_constant_s=1.0))
    assert np.all(np.diff(relaxing.s_m[0]) > 0.0)
    assert relaxing.s_m[0, -1] > held.s_m[0, -1] + 5.0
    ratio_end = 1.0 - 0.5 * np.exp(-3.0)
    assert relaxing.s_dot_mps[0, -1] == pytest.approx(ratio_end * ref.interp(ref.v_ref_mps, relaxing.s_m[:, -1])[0], rel=1e-9)
    nearly_held = predict_opponents(ref, s0, [0.0], v0, replace(base, speed_ratio_time_constant_s=100.0))
    travelled = [p.s_m[0, -1] - s0[0] for p in (held, nearly_held)]
    assert travelled[0] < travelled[1] < 1.02 * travelled[0]  # r(3 s) = 0.515 against 0.5


def test_a_car_closing_on_one_ahead_in_its_lane_keeps_the_follow_gap(ref):
    """follow_gap_m: a fast car 20 m behind a slow one in its lane is predicted to close to the gap and then
    go at the leader's speed; one that is a lane over (3 m across) passes as before; the leader is unchanged."""
    config = replace(CONSTANT, follow_gap_m=8.0)
    s0, speeds = [500.0, 520.0, 500.0], [40.0, 20.0, 40.0]
    free = predict_opponents(ref, s0, [0.0, 0.0, 3.5], speeds, CONSTANT)
    pred = predict_opponents(ref, s0, [0.0, 0.0, 3.5], speeds, config)
    gap = pred.s_m[1] - pred.s_m[0]
    assert gap.min() == pytest.approx(8.0)
    assert free.s_m[0, -1] > free.s_m[1, -1]  # unconstrained, it would have driven through the leader
    np.testing.assert_allclose(pred.s_dot_mps[0, free.s_m[1] - free.s_m[0] < 8.0 - 1e-9], 20.0)
    np.testing.assert_allclose(pred.s_m[1], free.s_m[1])
    np.testing.assert_allclose(pred.s_m[2], free.s_m[2])  # a lane over: not held up


def test_a_car_measured_braking_is_predicted_to_keep_braking_for_the_hold_time(ref):
    """brake_hold_s: a car at 30 m/s braking at 10 m/s^2 (hold 1 s) is predicted at s0 + 30 t - 5 t^2 to 1 s, then
    at 20 m/s; one braking at 20 m/s^2 from 10 m/s stands after 0.5 s; one accelerating, or without a measured
    acceleration, or with the setting off, is the speed model's."""
    config = replace(CONSTANT, brake_hold_s=1.0)
    s0, d0, speeds, accel = [500.0, 900.0, 1300.0], [0.0, 0.0, 0.0], [30.0, 10.0, 30.0], [-10.0, -20.0, 3.0]
    pred = predict_opponents(ref, s0, d0, speeds, config, None, accel)
    t = pred.t_s
    tb = np.minimum(t, 1.0)
    np.testing.assert_allclose(pred.s_m[0], 500.0 + 30.0 * tb - 5.0 * tb**2 + 20.0 * (t - tb))
    np.testing.assert_allclose(pred.s_dot_mps[0], np.maximum(30.0 - 10.0 * t, 20.0))
    np.testing.assert_allclose(pred.s_m[1, t >= 0.5], 902.5)
    np.testing.assert_allclose(pred.s_dot_mps[1, t >= 0.5], 0.0, atol=1e-12)
    free = predict_opponents(ref, s0, d0, speeds, CONSTANT)
    np.testing.assert_allclose(pred.s_m[2], free.s_m[2])
    np.testing.assert_allclose(predict_opponents(ref, s0, d0, speeds, config).s_m, free.s_m)
    np.testing.assert_allclose(predict_opponents(ref, s0, d0, speeds, replace(CONSTANT, brake_hold_s=0.0), None, accel).s_m, free.s_m)
    with pytest.raises(ValueError):
        predict_opponents(ref, s0, d0, speeds, config, None, [-1.0, 0.0])


def test_the_braking_prediction_never_predicts_a_car_further_on_than_the_speed_model(ref):
    """The race-line model already brakes into a corner: where it predicts a car slower, it is kept."""
    base = load_prediction_config()
    s0 = np.linspace(0.0, ref.length_m, 40, endpoint=False)
    speeds, accel = np.full(40, 45.0), np.full(40, -4.0)
    free = predict_opponents(ref, s0, np.zeros(40), speeds, base)
    pred = predict_opponents(ref, s0, np.zeros(40), speeds, replace(base, brake_hold_s=2.0), None, accel)
    ahead = np.mod(pred.s_m - s0[:, None], ref.length_m)
    assert np.all(ahead <= np.mod(free.s_m - s0[:, None], ref.length_m) + 1e-9)
    assert np.any(ahead < np.mod(free.s_m - s0[:, None], ref.length_m) - 1.0)


@pytest.mark.parametrize("track", ["YasMarina", "Monza"])
def test_the_compiled_braking_and_lateral_steps_are_the_numpy_ones(track):
    """_keep_braking's and _lateral's compiled loops against their numpy formulations (compiled=False), bit for
    bit, signs of zero included: random cars braking or not (a0 of 0 and -0.0 too), short and long holds, cars
    beyond an edge, lateral speeds of either sign and none."""
    from hybrid_planner_ros.prediction import _keep_braking, _lateral
    from hybrid_planner_ros.sim import cached_reference

    ref = cached_reference(track)
    rng = np.random.default_rng(9)
    t = np.arange(1, 31) * 0.1
    for case in range(200):
        n = int(rng.integers(1, 6))
        s0 = rng.uniform(0.0, ref.length_m, n)
        v0 = rng.choice([0.0, rng.uniform(0.0, 90.0)], n)
        a0 = rng.choice([0.0, -0.0, rng.uniform(-30.0, 10.0), -1e-12], n)
        s = s0[:, None] + rng.uniform(0.5, 1.5, (n, 1)) * v0[:, None] * t[None, :]
        s_dot = rng.uniform(0.0, 90.0, (n, t.size))
        hold = float(rng.choice([0.1, 2.0, 10.0]))
        for ours, theirs in zip(_keep_braking(s0, v0, a0, t, s, s_dot, hold), _keep_braking(s0, v0, a0, t, s, s_dot, hold, compiled=False)):
            assert np.array_equal(ours, theirs) and np.array_equal(np.signbit(ours), np.signbit(theirs))
        d0 = rng.uniform(-12.0, 12.0, n)
        d_dot0 = rng.choice([0.0, rng.normal(0.0, 3.0)], n) if case % 3 else rng.normal(0.0, 3.0, n)
        at = ref.at(np.mod(s, ref.length_m))
        tau = float(rng.choice([0.3, 1.0, 4.0]))
        ours_d, ours_rate = _lateral(ref, at, d0, d_dot0, t, tau)
        theirs_d, theirs_rate = _lateral(ref, at, d0, d_dot0, t, tau, compiled=False)
        assert np.array_equal(ours_d, theirs_d) and np.array_equal(np.signbit(ours_d), np.signbit(theirs_d))
        assert (ours_rate is None) == (theirs_rate is None)
        if ours_rate is not None:
            assert np.array_equal(ours_rate, theirs_rate) and np.array_equal(np.signbit(ours_rate), np.signbit(theirs_rate))
