"""IRP construction (hybrid_planner_ros.game.irp) against hand-computed values, on Yas Marina.

The scenarios sit around s = 2000 m, where both half-widths exceed 6.5 m over the whole horizon, so the
clip (margin 1.15 m) is inactive unless a test asks for it.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from conftest import NUMPY_FLOAT64_IS_LIBM

from hybrid_planner_ros.game import (
    THETA_HIGH,
    THETA_LOW,
    AgentState,
    Theta,
    build_irp,
    clip_bounds,
    irp_grid,
    lateral_shift,
    load_irp_config,
    wrap_gap,
)
from hybrid_planner_ros.planning.types import IRP

S0 = 2000.0
THETA = Theta(p_vel=1.0, p_amp=0.3, p_decay=0.1, p_block=0.5)


def gauss(s, s_i, p_decay, length=10.0):
    return np.exp(-p_decay * ((np.asarray(s) - s_i) / length) ** 2)


def test_theta_ranges_are_table_one():
    np.testing.assert_allclose(THETA_LOW, [0.85, 0.1, 0.01, 0.0])
    np.testing.assert_allclose(THETA_HIGH, [1.1, 1.2, 0.5, 1.0])
    mid = Theta.middle()
    np.testing.assert_allclose(mid.normalised(), 0.5)
    np.testing.assert_allclose(Theta.from_normalised(THETA.normalised()).as_array(), THETA.as_array())
    np.testing.assert_allclose(Theta.from_array([2.0, -1.0, 0.3, 0.5], clip=True).as_array(), [1.1, 0.1, 0.3, 0.5])


@pytest.mark.parametrize(
    "values, name",
    [((0.8, 0.5, 0.1, 0.5), "p_vel"), ((1.0, 1.3, 0.1, 0.5), "p_amp"), ((1.0, 0.5, 0.0, 0.5), "p_decay"), ((1.0, 0.5, 0.1, -0.1), "p_block")],
)
def test_theta_out_of_range_is_rejected(values, name):
    with pytest.raises(ValueError, match=name):
        Theta(*values)


def test_bad_inputs_are_rejected():
    with pytest.raises(ValueError, match="v_mps"):
        AgentState(0.0, 0.0, -1.0)
    with pytest.raises(ValueError, match="finite"):
        AgentState(float("nan"), 0.0, 1.0)
    with pytest.raises(ValueError, match="finite"):
        AgentState(10**400, 0.0, 1.0)  # an int no float holds
    with pytest.raises(ValueError, match="horizon_m"):
        replace(load_irp_config(), horizon_m=0.0)
    with pytest.raises(ValueError, match="block_range_m"):
        replace(load_irp_config(), block_range_m=-1.0)
    with pytest.raises(ValueError, match="4 values"):
        Theta.from_array([1.0, 0.5])


def test_no_opponent_gives_the_race_line(yas):
    ego = AgentState(S0, 1.0, 50.0)
    path = build_irp(yas, ego, [], THETA)
    assert isinstance(path.irp, IRP)
    np.testing.assert_allclose(path.irp.s_m, S0 + 2.0 * np.arange(126))
    np.testing.assert_array_equal(path.irp.d_m, 0.0)
    x, y = yas.to_cartesian(path.irp.s_m, 0.0 * path.irp.s_m)
    np.testing.assert_allclose(path.x_m, x)
    np.testing.assert_allclose(path.y_m, y)
    np.testing.assert_allclose(np.cos(path.yaw_rad - yas.heading(path.irp.s_m)), 1.0, atol=1e-12)


def test_opponents_out_of_range_give_the_race_line(yas):
    ego = AgentState(S0, 0.0, 50.0)
    far_behind = AgentState(S0 - 61.0, 1.0, 60.0)
    slower_behind = AgentState(S0 - 20.0, 1.0, 45.0)
    far_ahead = AgentState(S0 + 61.0, 1.0, 40.0)
    path = build_irp(yas, ego, [far_behind, slower_behind, far_ahead], THETA)
    np.testing.assert_array_equal(path.irp.d_m, 0.0)


def test_blocking_shift_towards_an_approaching_opponent(yas):
    ego = AgentState(S0, 0.0, 45.0)
    opp = AgentState(S0 - 20.0, 1.0, 50.0)  # 20 m behind, 5 m/s faster
    path = build_irp(yas, ego, [opp], THETA)
    # At the ego: d_i (1 - exp(-p_block dv)) exp(-p_decay ((s - s_i) / 10)^2) = 1 * (1 - e^-2.5) * e^-0.4.
    expected_at_ego = 1.0 * (1.0 - math.exp(-0.5 * 5.0)) * math.exp(-0.1 * 2.0**2)
    assert path.irp.d_m[0] == pytest.approx(expected_at_ego, rel=1e-12)
    assert expected_at_ego == pytest.approx(0.615297, abs=1e-6)
    s = path.irp.s_m
    np.testing.assert_allclose(path.irp.d_m, (1.0 - math.exp(-2.5)) * gauss(s, S0 - 20.0, 0.1), rtol=1e-12)
    np.testing.assert_allclose(path.d_raw_m, path.irp.d_m)
    # Towards the opponent: an opponent on the right pulls the path to the right.
    right = build_irp(yas, ego, [AgentState(S0 - 20.0, -1.0, 50.0)], THETA)
    np.testing.assert_allclose(right.irp.d_m, -path.irp.d_m)


def test_blocking_in_metres_literally(yas):
    """decay_length_m = 1 is the paper's formula with s in metres: the shift is gone a few metres on."""
    ego = AgentState(S0, 0.0, 45.0)
    opp = AgentState(S0 - 2.0, 1.0, 50.0)
    path = build_irp(yas, ego, [opp], THETA, replace(load_irp_config(), decay_length_m=1.0))
    expected = (1.0 - math.exp(-2.5)) * np.exp(-0.1 * (path.irp.s_m - (S0 - 2.0)) ** 2)
    np.testing.assert_allclose(path.irp.d_m, expected, rtol=1e-12)
    assert path.irp.d_m[5] < 1e-5


def test_overtaking_shift_away_from_the_opponent(yas):
    ego = AgentState(S0, 0.0, 50.0)
    opp = AgentState(S0 + 30.0, 1.0, 45.0)  # ahead, 1 m to the left of the ego: pass on the right
    path = build_irp(yas, ego, [opp], THETA)
    s = path.irp.s_m
    w_right = yas.interp(yas.w_right_m, s)
    expected = -0.3 * w_right * gauss(s, S0 + 30.0, 0.1)
    np.testing.assert_allclose(path.irp.d_m, expected, rtol=1e-12)
    k = int(np.argmin(np.abs(s - (S0 + 30.0))))  # at the opponent: G = 1
    assert path.irp.d_m[k] == pytest.approx(-0.3 * float(yas.interp(yas.w_right_m, np.array(S0 + 30.0))), rel=1e-12)
    # The ego already left of the opponent passes on the left.
    left = build_irp(yas, AgentState(S0, 2.0, 50.0), [opp], THETA)
    np.testing.assert_allclose(left.irp.d_m, 0.3 * yas.interp(yas.w_left_m, s) * gauss(s, S0 + 30.0, 0.1), rtol=1e-12)


def test_blocking_fades_out_while_the_car_behind_overlaps(yas):
    """block_overlap_gap_m = G: no blocking shift within G behind the ego, the full shift from 2 G, linear between."""
    config = replace(load_irp_config(), block_overlap_gap_m=5.0)
    ego = AgentState(S0, 0.0, 45.0)
    full = 1.0 - math.exp(-0.5 * 5.0)
    for behind, scale in ((3.0, 0.0), (5.0, 0.0), (7.5, 0.5), (10.0, 1.0), (20.0, 1.0)):
        path = build_irp(yas, ego, [AgentState(S0 - behind, 1.0, 50.0)], THETA, config)
        np.testing.assert_allclose(path.irp.d_m, scale * full * gauss(path.irp.s_m, S0 - behind, 0.1), rtol=1e-12, atol=1e-15)
    # Off (G = 0), an overlapping car behind is blocked in full: the published construction.
    path = build_irp(yas, ego, [AgentState(S0 - 3.0, 1.0, 50.0)], THETA)
    assert path.irp.d_m[0] == pytest.approx(full * math.exp(-0.1 * 0.3**2), rel=1e-12)


def test_passing_shift_keeps_clear_of_the_opponent(yas):
    """pass_clearance_m = C: the passing offset is at least C beside the opponent's own offset."""
    config = replace(load_irp_config(), pass_clearance_m=2.5)
    ego = AgentState(S0, -2.0, 50.0)
    opp = AgentState(S0 + 30.0, -1.0, 45.0)  # ahead and 1 m to the right: the ego (right of it) passes right
    path = build_irp(yas, ego, [opp], THETA, config)
    s = path.irp.s_m
    w_right = yas.interp(yas.w_right_m, s)
    # p_amp w_r = 0.3 w_r (about 2 m here) would leave the ego 1 m from the opponent: C pushes it to d_i - C = -3.5.
    expected = -np.maximum(0.3 * w_right, -(-1.0) + 2.5) * gauss(s, S0 + 30.0, 0.1)
    np.testing.assert_allclose(path.irp.d_m, expected, rtol=1e-12)
    k = int(np.argmin(np.abs(s - (S0 + 30.0))))
    assert abs(path.irp.d_m[k] - opp.d_m) >= 2.5 - 1e-9
    # An opponent on the other side of the race line already leaves room: the published shift is kept.
    far = build_irp(yas, AgentState(S0, -2.0, 50.0), [AgentState(S0 + 30.0, 2.0, 45.0)], THETA, config)
    np.testing.assert_allclose(far.irp.d_m, -0.3 * w_right * gauss(s, S0 + 30.0, 0.1), rtol=1e-12)


def test_overtaking_level_with_the_opponent_takes_the_roomier_side(yas):
    s_opp = S0 + 30.0
    w_l = float(yas.interp(yas.w_left_m, np.array(s_opp)))
    w_r = float(yas.interp(yas.w_right_m, np.array(s_opp)))
    d_opp = 0.2  # within the 0.5 m dead band of the ego at d = 0
    side = 1.0 if w_l - d_opp >= w_r + d_opp else -1.0
    path = build_irp(yas, AgentState(S0, 0.0, 50.0), [AgentState(s_opp, d_opp, 45.0)], THETA)
    k = int(np.argmin(np.abs(path.irp.s_m - s_opp)))
    assert np.sign(path.irp.d_m[k]) == side


def test_clipping_at_both_bounds(yas):
    theta = Theta(1.0, 1.2, 0.01, 1.0)
    s = irp_grid(S0)
    low, high = clip_bounds(yas, s, 1.15)
    np.testing.assert_allclose(high, yas.interp(yas.w_left_m, s) - 1.15)
    # Pass on the right with p_amp = 1.2: the raw shift exceeds the right bound near the opponent.
    path = build_irp(yas, AgentState(S0, 0.0, 50.0), [AgentState(S0 + 30.0, 1.0, 45.0)], theta)
    clipped = path.d_raw_m < low
    assert clipped.any()
    np.testing.assert_allclose(path.irp.d_m[clipped], low[clipped])
    np.testing.assert_allclose(path.irp.d_m[~clipped], path.d_raw_m[~clipped])
    # Block an opponent 3 m outside the left edge: clipped at the left bound at the ego.
    w_l0 = float(yas.interp(yas.w_left_m, np.array(S0 - 5.0)))
    path = build_irp(yas, AgentState(S0, 0.0, 45.0), [AgentState(S0 - 5.0, w_l0 + 3.0, 60.0)], theta)
    assert path.d_raw_m[0] > high[0]
    assert path.irp.d_m[0] == pytest.approx(high[0])
    assert np.all(path.irp.d_m <= high + 1e-12) and np.all(path.irp.d_m >= low - 1e-12)
    # Margin 0: the paper's clip at the track edges.
    edge = build_irp(yas, AgentState(S0, 0.0, 45.0), [AgentState(S0 - 5.0, w_l0 + 3.0, 60.0)], theta, replace(load_irp_config(), clip_margin_m=0.0))
    assert edge.irp.d_m[0] == pytest.approx(float(yas.interp(yas.w_left_m, np.array(S0))))


def test_shifts_of_several_opponents_add_up(yas):
    ego = AgentState(S0, 0.0, 45.0)
    behind = AgentState(S0 - 15.0, 0.8, 52.0)
    ahead = AgentState(S0 + 40.0, -0.9, 40.0)
    both = build_irp(yas, ego, [behind, ahead], THETA)
    one = build_irp(yas, ego, [behind], THETA)
    two = build_irp(yas, ego, [ahead], THETA)
    np.testing.assert_allclose(both.d_raw_m, one.d_raw_m + two.d_raw_m, atol=1e-12)


def test_gaps_wrap_over_the_start_line(yas):
    length = yas.length_m
    assert float(wrap_gap(6.0 - (length - 10.0), length)) == pytest.approx(16.0)
    ego = AgentState(length - 10.0, 0.0, 50.0)
    opp = AgentState(6.0, 1.0, 45.0)  # 16 m ahead, across the line (on the 2 m grid)
    path = build_irp(yas, ego, [opp], THETA)
    assert path.irp.s_m[-1] > length  # the IRP runs on past the lap length
    k = int(np.argmin(np.abs(path.irp.s_m - (length + 6.0))))  # at the opponent's lap copy: G = 1
    assert path.irp.s_m[k] == pytest.approx(length + 6.0)
    assert path.irp.d_m[k] == pytest.approx(-0.3 * float(yas.interp(yas.w_right_m, np.array(6.0))), rel=1e-9)
    expected = -0.3 * yas.interp(yas.w_right_m, path.irp.s_m) * gauss(path.irp.s_m, length + 6.0, 0.1)
    np.testing.assert_allclose(path.irp.d_m, expected, rtol=1e-9)


def test_poses_follow_the_shifted_path(yas):
    path = build_irp(yas, AgentState(S0, 0.0, 45.0), [AgentState(S0 - 20.0, 1.0, 50.0)], THETA)
    x, y = yas.to_cartesian(path.irp.s_m, path.irp.d_m)
    np.testing.assert_allclose(path.x_m, x)
    np.testing.assert_allclose(path.y_m, y)
    chord = np.arctan2(np.diff(path.y_m), np.diff(path.x_m))
    mid = 0.5 * (path.yaw_rad[1:] + path.yaw_rad[:-1])
    assert np.max(np.abs(np.angle(np.exp(1j * (chord - mid))))) < 0.01


from hypothesis import given, settings, strategies as st  # noqa: E402

_unit = st.floats(0.0, 1.0)


@settings(max_examples=60, deadline=None)
@given(
    s_ego=st.floats(0.0, 5400.0),
    gaps=st.lists(st.floats(-80.0, 80.0), min_size=0, max_size=3),
    d=st.lists(st.floats(-12.0, 12.0), min_size=4, max_size=4),
    dv=st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3),
    u=st.lists(_unit, min_size=4, max_size=4),
)
def test_irp_stays_inside_the_clip_bounds(yas, s_ego, gaps, d, dv, u):
    theta = Theta.from_normalised(u)
    ego = AgentState(s_ego, d[0], 50.0)
    opponents = [AgentState(s_ego + g, d[k + 1], 50.0 + dv[k]) for k, g in enumerate(gaps)]
    path = build_irp(yas, ego, opponents, theta)
    low, high = clip_bounds(yas, path.irp.s_m, load_irp_config().clip_margin_m)
    assert np.all(path.irp.d_m >= low - 1e-12) and np.all(path.irp.d_m <= high + 1e-12)
    assert np.all(np.isfinite(path.x_m)) and np.all(np.isfinite(path.yaw_rad))
    # Clearly out of range (1e-6 m from the 60 m edges, where s_ego + g - s_ego may round across them).
    if not any(0.0 < g <= 60.0 + 1e-6 or (-60.0 - 1e-6 <= g < 0.0 and dv[k] > 0.0) for k, g in enumerate(gaps)):
        np.testing.assert_array_equal(path.irp.d_m, 0.0)


def test_a_pass_lasts_until_the_overtaken_car_is_the_hold_gap_behind(yas):
    """pass_hold_gap_m = H: a car up to H behind the ego is still being passed (the passing shift, to the ego's
    side of it), never blocked towards; beyond H the published rules (a block of a faster car, nothing for a
    slower one). Off (0), a pass ends at level noses."""
    config = replace(load_irp_config(), pass_hold_gap_m=6.0)
    ego = AgentState(S0, 0.5, 40.0)
    s_grid = build_irp(yas, ego, [], THETA).irp.s_m
    w_left = yas.interp(yas.w_left_m, s_grid)
    for v_other in (20.0, 50.0):  # slower (dropping back) and faster (closing) than the ego
        beside = AgentState(S0 - 3.0, -3.0, v_other)  # 3 m behind, 3.5 m to the right of the ego
        held = build_irp(yas, ego, [beside], THETA, config)
        np.testing.assert_allclose(held.irp.d_m, 0.3 * w_left * gauss(s_grid, S0 - 3.0, 0.1), rtol=1e-12)
    published_slower = build_irp(yas, ego, [AgentState(S0 - 3.0, -3.0, 20.0)], THETA)
    assert np.all(published_slower.irp.d_m == 0.0)
    published_faster = build_irp(yas, ego, [AgentState(S0 - 3.0, -3.0, 50.0)], THETA)
    assert np.all(published_faster.irp.d_m <= 0.0) and published_faster.irp.d_m.min() < 0.0  # towards it: a block
    # Beyond H a faster car behind is blocked as before.
    far = AgentState(S0 - 10.0, -3.0, 50.0)
    np.testing.assert_allclose(build_irp(yas, ego, [far], THETA, config).irp.d_m, build_irp(yas, ego, [far], THETA).irp.d_m, rtol=1e-12)


def _numpy_irp(ref, ego, opponents, theta, config):
    """(d_raw, d_irp, x, y, yaw) as numpy formulated them before game.irp_kernel, kept as its reference (the
    module doc's equations, vectorised over the opponents in range and the grid)."""
    from hybrid_planner_ros.rates import gradient_along_last_axis

    s_grid = irp_grid(ego.s_m, config)
    grid = ref.at(s_grid)
    w_left, w_right = grid.interp(ref.w_left_m), grid.interp(ref.w_right_m)
    d_raw = np.zeros_like(s_grid)
    if opponents:
        s_i, d_i, v_i = (np.array([getattr(o, name) for o in opponents]) for name in ("s_m", "d_m", "v_mps"))
        gap = wrap_gap(s_i - ego.s_m, ref.length_m)
        dv = v_i - ego.v_mps
        hold = config.pass_hold_gap_m
        block = (gap < -hold) & (-gap <= config.block_range_m) & (dv > 0.0)
        active = block | ((gap > -hold) & (gap <= config.overtake_range_m))
        if np.any(active):
            s_i, d_i, gap, dv, block = s_i[active], d_i[active], gap[active], dv[active], block[active]
            z = (s_grid[None, :] - (ego.s_m + gap)[:, None]) / config.decay_length_m
            gauss = np.exp(-theta.p_decay * z * z)
            blocking = d_i * (1.0 - np.exp(-theta.p_block * np.maximum(dv, 0.0)))
            if config.block_overlap_gap_m > 0.0:
                blocking = blocking * np.clip((-gap - config.block_overlap_gap_m) / config.block_overlap_gap_m, 0.0, 1.0)
            rel = ego.d_m - d_i
            at = ref.at(s_i)
            roomier = np.where(at.interp(ref.w_left_m) - d_i >= at.interp(ref.w_right_m) + d_i, 1.0, -1.0)
            side = np.where(np.abs(rel) >= config.side_deadband_m, np.sign(rel), roomier)
            passing = theta.p_amp * np.where(side[:, None] > 0.0, w_left[None, :], w_right[None, :])
            if config.pass_clearance_m > 0.0:
                passing = np.maximum(passing, (side * d_i + config.pass_clearance_m)[:, None])
            d_raw = (np.where(block[:, None], blocking[:, None], side[:, None] * passing) * gauss).sum(axis=0)
    low, high = np.minimum(-w_right + config.clip_margin_m, 0.0), np.maximum(w_left - config.clip_margin_m, 0.0)
    d_irp = np.clip(d_raw, low, high)
    x, y = grid.to_cartesian(d_irp)
    slope = gradient_along_last_axis(d_irp, s_grid)
    yaw = grid.heading() + np.arctan2(slope, 1.0 - grid.interp(ref.kappa_1pm) * d_irp)
    return d_raw, d_irp, x, y, np.mod(yaw + np.pi, 2.0 * np.pi) - np.pi


@pytest.mark.parametrize("track", ["yas", "monza"])
def test_compiled_irp_matches_the_numpy_formulation(track, request):
    """The kernel against _numpy_irp on random states: opponents on any lap copy, ahead, behind, beside, out of
    range; every setting's branch. The same bits on a host where numpy's float64 exp is libm's (one without
    AVX-512, as this project's machine); 1e-12 elsewhere."""
    ref = request.getfixturevalue(track)
    rng = np.random.default_rng(7)
    base = load_irp_config()
    for trial in range(400):
        s0 = rng.uniform(-100.0, ref.length_m + 100.0)
        ego = AgentState(s0, rng.uniform(-4.0, 4.0), rng.uniform(0.0, 80.0))
        laps = rng.choice([0.0, ref.length_m, -ref.length_m], size=3)
        opponents = [
            AgentState(s0 + rng.uniform(-150.0, 150.0) + laps[k], rng.uniform(-6.0, 6.0), rng.uniform(0.0, 90.0)) for k in range(rng.integers(0, 4))
        ]
        theta = Theta.from_normalised(rng.uniform(0.0, 1.0, 4))
        config = base
        if trial % 3 == 1:
            config = replace(
                base, block_overlap_gap_m=rng.uniform(0.0, 10.0), pass_clearance_m=rng.uniform(0.0, 4.0), pass_hold_gap_m=rng.uniform(0.0, 10.0)
            )
        elif trial % 3 == 2:
            config = replace(
                base,
                block_overlap_gap_m=0.0,
                pass_clearance_m=0.0,
                pass_hold_gap_m=0.0,
                side_deadband_m=0.0,
                clip_margin_m=0.0,
                spacing_m=rng.uniform(0.5, 5.0),
            )
        path = build_irp(ref, ego, opponents, theta, config)
        expected = _numpy_irp(ref, ego, opponents, theta, config)
        for got, want in zip((path.d_raw_m, path.irp.d_m, path.x_m, path.y_m, path.yaw_rad), expected):
            if NUMPY_FLOAT64_IS_LIBM:
                np.testing.assert_array_equal(got, want)
            else:
                np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(path.irp.s_m, irp_grid(s0, config))


def test_lateral_shift_rejects_a_bad_grid(yas):
    ego = AgentState(S0, 0.0, 50.0)
    for grid in (np.array([S0, np.nan, S0 + 4.0]), np.full((2, 3), S0), np.array([S0])):
        with pytest.raises(ValueError, match="grid"):
            lateral_shift(yas, grid, ego, [], THETA)
