"""The fused evaluation (planning/fused.py) against the numpy reference: on 50 random states per track, with
opponents and an IRP, the same feasible set, the same violations and costs to 1e-9 relative, the same choice."""

from dataclasses import replace

import numpy as np
import pytest

from hybrid_planner_ros.planning import IRP, FrenetState, Predictions, SamplingPlanner, candidate_costs, check_feasibility, load_planner_config
from hybrid_planner_ros.planning.candidates import generate_candidates
from hybrid_planner_ros.planning.fused import exp_nonpositive, fused_evaluation
from hybrid_planner_ros.sim.runner import cached_reference, cached_vehicle

N_STATES = 50


def random_case(ref, rng):
    s0 = float(rng.uniform(0.0, ref.length_m))
    v_rl = float(ref.interp(ref.v_ref_mps, np.array(s0)))
    state = FrenetState(
        s0,
        float(rng.uniform(0.3, 1.1) * v_rl),
        float(rng.uniform(-4.0, 3.0)),
        float(rng.uniform(-2.5, 2.5)),
        float(rng.uniform(-2.0, 2.0)),
        float(rng.uniform(-1.0, 1.0)),
    )
    t = np.arange(1, 31) * 0.1
    n_opp = int(rng.integers(0, 3))
    gaps = rng.uniform(-40.0, 60.0, n_opp)
    speeds = rng.uniform(0.7, 1.2, n_opp) * v_rl
    predictions = (
        Predictions(
            np.tile(t, (n_opp, 1)),
            np.mod(s0 + gaps[:, None] + speeds[:, None] * t, ref.length_m),
            np.tile(rng.uniform(-3.0, 3.0, (n_opp, 1)), (1, t.size)),
        )
        if n_opp
        else None
    )
    grid = s0 + np.arange(0.0, 250.0, 2.0)
    irp = IRP(grid, rng.uniform(0.5, 3.0) * np.sin(grid / rng.uniform(20.0, 80.0))) if rng.random() < 0.7 else None
    return state, predictions, irp, float(rng.uniform(0.85, 1.1)), float(rng.choice([0.0, 1.0, 10.0, 1e4]))


@pytest.mark.parametrize("track", ["YasMarina", "Monza"])
@pytest.mark.parametrize("gg_shape", ["ellipse", "diamond"])
def test_fused_evaluation_equals_the_numpy_reference(track, gg_shape):
    ref, vehicle = cached_reference(track), cached_vehicle()
    config = load_planner_config().replace(gg_shape=gg_shape)
    planner = SamplingPlanner.create(ref, vehicle, config)
    rng = np.random.default_rng(7)
    for _ in range(N_STATES if gg_shape == "ellipse" else N_STATES // 5):
        state, predictions, irp, p_vel, w_strat = random_case(ref, rng)
        full = generate_candidates(planner.tables, vehicle, config, state, p_vel)
        lean = generate_candidates(planner.tables, vehicle, config, state, p_vel, kinematics=False)
        assert lean.kin is None
        feas_ref = check_feasibility(full, vehicle, config)
        cost_ref = candidate_costs(full, config, ref.length_m, predictions, irp, p_vel, w_strat)
        feas, cost = fused_evaluation(lean, vehicle, config, ref.length_m, predictions, irp, p_vel, w_strat)
        np.testing.assert_array_equal(feas.feasible, feas_ref.feasible)
        assert feas.counts == feas_ref.counts
        for name in ("curvature_violation", "bounds_violation_m", "acceleration_violation"):
            np.testing.assert_allclose(getattr(feas, name), getattr(feas_ref, name), rtol=1e-9, atol=1e-12)
        for name in ("total", "performance", "strategy"):
            np.testing.assert_allclose(getattr(cost, name), getattr(cost_ref, name), rtol=1e-9, atol=1e-12)


def test_the_feasible_only_evaluation_gives_the_feasible_candidates_the_same_bits_and_the_rest_inf():
    """all_costs False (what the planner asks first): the same checks, the feasible candidates' costs bit for bit
    those of the full evaluation, every other cost inf; on states with none feasible too."""
    ref, vehicle, config = cached_reference("Monza"), cached_vehicle(), load_planner_config()
    planner = SamplingPlanner.create(ref, vehicle, config)
    rng = np.random.default_rng(3)
    none_feasible = 0
    for _ in range(30):
        state, predictions, irp, p_vel, w_strat = random_case(ref, rng)
        lean = generate_candidates(planner.tables, vehicle, config, state, p_vel, kinematics=False)
        feas, cost = fused_evaluation(lean, vehicle, config, ref.length_m, predictions, irp, p_vel, w_strat)
        feas_only, cost_only = fused_evaluation(lean, vehicle, config, ref.length_m, predictions, irp, p_vel, w_strat, all_costs=False)
        assert feas_only.counts == feas.counts
        np.testing.assert_array_equal(feas_only.feasible, feas.feasible)
        for name in ("curvature_violation", "bounds_violation_m", "acceleration_violation"):
            np.testing.assert_array_equal(getattr(feas_only, name), getattr(feas, name))
        ok = feas.feasible
        for name in ("total", "performance", "strategy"):
            np.testing.assert_array_equal(getattr(cost_only, name)[ok], getattr(cost, name)[ok])
        assert np.all(np.isinf(cost_only.total[~ok])) and np.all(np.isinf(cost_only.performance[~ok]))
        assert np.all(np.isinf(cost_only.strategy[~ok]) if irp is not None else cost_only.strategy == 0.0)  # no IRP: J_strat = 0
        none_feasible += not ok.any()
    assert none_feasible == 0 or none_feasible < 30


def test_a_pool_with_none_feasible_falls_back_on_every_candidates_cost():
    """With no candidate feasible the planner evaluates again with every cost: its fallback choice is the numpy
    reference's (which always has every cost)."""
    ref, vehicle, config = cached_reference("YasMarina"), cached_vehicle(), load_planner_config()
    fused, reference = SamplingPlanner.create(ref, vehicle, config), SamplingPlanner.create(ref, vehicle, config.replace(evaluation="numpy"))
    width = float(ref.interp(ref.w_left_m, np.array(100.0)))
    state = FrenetState(100.0, 60.0, 0.0, width + 3.0, 4.0, 0.0)  # far outside the left edge, still moving out
    a, b = fused.plan(state), reference.plan(state)
    assert a.fallback and b.fallback and a.counts.feasible == 0
    assert a.index == b.index and np.isfinite(a.cost) and a.cost == pytest.approx(b.cost, rel=1e-9)


@pytest.mark.parametrize("track", ["YasMarina", "Monza"])
def test_fused_and_numpy_planners_choose_the_same_trajectory(track):
    ref, vehicle = cached_reference(track), cached_vehicle()
    config = load_planner_config()
    assert config.evaluation == "fused"  # the shipped default
    fused, reference = SamplingPlanner.create(ref, vehicle, config), SamplingPlanner.create(ref, vehicle, config.replace(evaluation="numpy"))
    rng = np.random.default_rng(11)
    for _ in range(N_STATES):
        state, predictions, irp, p_vel, w_strat = random_case(ref, rng)
        a, b = fused.plan(state, predictions, irp, p_vel, w_strat), reference.plan(state, predictions, irp, p_vel, w_strat)
        assert a.index == b.index and a.fallback == b.fallback and a.counts == b.counts
        assert a.cost == pytest.approx(b.cost, rel=1e-9, abs=1e-12) and a.strategy_cost == pytest.approx(b.strategy_cost, rel=1e-9, abs=1e-12)
        for name in ("x_m", "y_m", "yaw_rad", "kappa_1pm", "v_mps", "ax_mps2", "ay_mps2", "d_m", "s_m"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-9)


def test_the_kernels_exp_matches_libm_on_the_exponents_it_sees():
    x = np.concatenate([-np.geomspace(1e-12, 700.0, 4000), [0.0, -1e-300]])
    ours = np.array([exp_nonpositive(v) for v in x])
    np.testing.assert_allclose(ours, np.exp(x), rtol=1e-12, atol=0)
    assert exp_nonpositive(0.0) == 1.0
    assert 0.0 < exp_nonpositive(-5000.0) <= 1.1 * np.exp(-700.0)  # floored at e^-700, far below anything a cost tells


def test_the_compiled_proximity_factors_are_the_numpy_ones():
    """fused.proximity_factors against cost.proximity_along on random predictions (uneven stamps, s jumping
    over the lap line, times before and after the stamps): the opponents' d the same bits, the factors within
    2 ulp. They were the same bits on the AVX2-only host; on a host with AVX-512 numpy's exp is its own SIMD
    loop, which differs from the scalar exp of the compiled code in the last bit for about 5 % of arguments
    (2 ulp once multiplied by w_pr)."""
    from hybrid_planner_ros.planning.cost import proximity_along
    from hybrid_planner_ros.planning.fused import proximity_factors

    ref, vehicle, config = cached_reference("YasMarina"), cached_vehicle(), load_planner_config()
    planner = SamplingPlanner.create(ref, vehicle, config)
    rng = np.random.default_rng(5)
    cands = generate_candidates(planner.tables, vehicle, config, FrenetState(ref.length_m - 30.0, 60.0, 0.0, 0.5, 0.0, 0.0), kinematics=False)
    for _ in range(100):
        stamps = np.unique(rng.uniform(-0.5, 3.5, int(rng.integers(2, 40))))
        if stamps.size < 2:
            continue
        times = np.vstack([stamps, stamps + rng.uniform(0.0, 0.2)])
        predictions = Predictions(times, rng.uniform(0.0, ref.length_m, times.shape), rng.uniform(-5.0, 5.0, times.shape))
        expected = proximity_along(cands, config, ref.length_m, predictions)
        got = proximity_factors(
            cands.s_m, cands.t_s, predictions.t_s, predictions.s_m, predictions.d_m, ref.length_m, config.w_proximity, config.proximity_ds_coeff_1pm2
        )
        np.testing.assert_array_max_ulp(expected[0], got[0], maxulp=2)
        assert np.array_equal(expected[1], got[1])


def test_the_compiled_opponent_tracks_are_the_numpy_ones_bit_for_bit():
    """fused.opponents_at (the contact check's opponents) against cost.opponents_at on random predictions
    (uneven stamps per opponent, s jumping over the lap line, times before and after the stamps)."""
    from hybrid_planner_ros.planning.cost import opponents_at
    from hybrid_planner_ros.planning.fused import opponents_at as compiled_opponents_at

    length = cached_reference("Monza").length_m
    rng = np.random.default_rng(8)
    for _ in range(200):
        stamps = np.unique(rng.uniform(-0.5, 3.5, int(rng.integers(2, 40))))
        if stamps.size < 2:
            continue
        times = np.vstack([stamps, stamps + rng.uniform(0.0, 0.2), stamps * 1.01])
        predictions = Predictions(times, rng.uniform(0.0, length, times.shape), rng.uniform(-5.0, 5.0, times.shape))
        t = np.sort(rng.uniform(-1.0, 4.0, int(rng.integers(1, 40))))
        expected = opponents_at(predictions, t, length)
        got = compiled_opponents_at(t, *(np.array(a, order="C") for a in (predictions.t_s, predictions.s_m, predictions.d_m)), length)
        assert np.array_equal(expected[0], got[0]) and np.array_equal(expected[1], got[1])


def test_the_compiled_irp_offsets_are_offset_at_bit_for_bit():
    """fused.irp_offsets (J_strat's d_IRP at every candidate's s) against IRP.offset_at: windows and whole-lap
    paths anywhere on the lap, queries over several laps, rows that go back in s, queries on the path's own points."""
    from hybrid_planner_ros.planning.fused import irp_offsets

    length = cached_reference("Monza").length_m
    rng = np.random.default_rng(9)
    for case in range(150):
        if case % 3 == 0:
            s = np.arange(0.0, length, 2.0) + rng.uniform(-100.0, 100.0)
        else:
            s = rng.uniform(-length, 2.0 * length) + np.cumsum(rng.uniform(0.5, 4.0, int(rng.integers(2, 300))))
        irp = IRP(s, rng.normal(size=s.size) * 3.0)
        query = rng.uniform(-2.0 * length, 3.0 * length) + np.cumsum(rng.uniform(-3.0, 10.0, (40, 30)), axis=1)
        query[:, 3] = s[min(5, s.size - 1)]
        assert np.array_equal(irp_offsets(irp, query, length), irp.offset_at(query, length))


def test_the_compiled_heading_footprint_is_the_numpy_one():
    """fused.footprint_reach against planner.footprint_reach's numpy path on random hypotheses (uniform and uneven
    stamps, two to twenty steps): within 2 ulp, the same bits where numpy's trigonometry is libm's (the AVX2-only
    host); numpy's own SIMD loops elsewhere may round the last bit otherwise, as for the proximity factors."""
    from hybrid_planner_ros.planning.planner import footprint_reach

    vehicle, config = cached_vehicle(), load_planner_config()
    assert config.collision_heading_footprint  # the shipped contact check turns the opponents' rectangles
    rng = np.random.default_rng(12)
    for case in range(200):
        n_t, n_h = int(rng.integers(2, 20)), int(rng.integers(1, 7))
        t = np.arange(1, n_t + 1) * 0.1 if case % 2 else np.cumsum(rng.uniform(0.05, 0.2, n_t))
        s = rng.uniform(0.0, 5000.0) + np.cumsum(rng.uniform(-1.0, 10.0, (n_h, n_t)), axis=1)
        d = rng.normal(size=(n_h, n_t)) * 3.0
        for expected, got in zip(footprint_reach(s, d, t, vehicle, config), footprint_reach(s, d, t, vehicle, config, compiled=True)):
            np.testing.assert_array_max_ulp(expected, got, maxulp=2)


def test_a_candidates_kinematics_without_kin_are_frenet_kinematics_bit_for_bit():
    """Candidates.kinematics_of on a fused pool (kin not computed: the compiled row) equals the row of the
    numpy kinematics of the same pool, every field, on random states."""
    from dataclasses import fields

    ref, vehicle, config = cached_reference("YasMarina"), cached_vehicle(), load_planner_config()
    planner = SamplingPlanner.create(ref, vehicle, config)
    rng = np.random.default_rng(10)
    for _ in range(40):
        state, *_ = random_case(ref, rng)
        full = generate_candidates(planner.tables, vehicle, config, state)
        lean = replace(full, kin=None)
        for pick in ((0, 0, 0), (1, 7, 13), (1, 14, 39), (0, int(rng.integers(15)), int(rng.integers(40)))):
            ours, numpy_row = lean.kinematics_of(pick), full.kinematics_of(pick)
            assert all(np.array_equal(getattr(ours, f.name), getattr(numpy_row, f.name)) for f in fields(numpy_row))


@pytest.mark.parametrize(("heading", "ego_heading", "closing_s"), [(False, False, 0.0), (True, False, 0.0), (True, True, 0.0), (True, False, 0.5)])
@pytest.mark.parametrize("track", ["YasMarina", "Monza"])
def test_the_compiled_contact_check_is_the_numpy_one(track, heading, ego_heading, closing_s):
    """planner.predicted_contact and first_contact_steps on a fused pool (fused.contact_pool, from the LateralSource) and on the same
    pool with its profiles (the numpy reference), with the shipped hypotheses and the rejoin and brake ones too,
    with the footprints aligned with the race line, turned by the opponents' headings, and the ego's turned too,
    and with the reach of cars moving across (collision_closing_time_s)."""
    from hybrid_planner_ros.planning.planner import first_contact_steps, predicted_contact

    ref, vehicle = cached_reference(track), cached_vehicle()
    config = replace(
        load_planner_config(),
        collision_rejoin_time_s=1.0,
        collision_brake_decel_mps2=3.0,
        collision_heading_footprint=heading,
        collision_ego_heading_footprint=ego_heading,
        collision_closing_time_s=closing_s,
    )
    assert config.collision_horizon_s > 0.0 and config.collision_hold_offset_m > 0.0
    planner = SamplingPlanner.create(ref, vehicle, config)
    rng = np.random.default_rng(11)
    flagged = 0
    for _ in range(N_STATES):
        state, predictions, _, p_vel, _ = random_case(ref, rng)
        if predictions is None:
            continue
        pools = [generate_candidates(planner.tables, vehicle, config, state, p_vel, kinematics=k) for k in (False, True)]
        fast, reference = (predicted_contact(c, predictions, ref.length_m, vehicle, config, planner.reference) for c in pools)
        assert pools[0].profiles is None  # the compiled path ran
        assert np.array_equal(fast, reference)
        first_fast, first_reference = (first_contact_steps(c, predictions, ref.length_m, vehicle, config, planner.reference) for c in pools)
        assert first_fast[1] == first_reference[1] and np.array_equal(first_fast[0], first_reference[0])
        flagged += int(fast.sum())
    assert flagged > 0


def test_the_first_cycle_after_the_warm_up_compiles_nothing_more():
    """A node's first plan must not wait for numba: every kernel the cycle calls was compiled (or loaded) for
    the argument types of the real call at planner creation, including the read-only, broadcast arrays of
    Predictions (a first trajectory that came 2 s late once failed the graph race)."""
    from hybrid_planner_ros.planning import candidates, fused

    ref, vehicle, config = cached_reference("YasMarina"), cached_vehicle(), load_planner_config()
    planner = SamplingPlanner.create(ref, vehicle, config)
    assert config.collision_horizon_s > 0.0  # the shipped contact check runs in the cycle
    kernels = (
        fused.evaluate_pool,
        fused.proximity_factors,
        fused.opponents_at,
        fused.contact_pool,
        fused._irp_offsets,
        fused.footprint_reach,
        candidates._lateral_profiles,
        candidates._lookup_grid,
        candidates._kinematics_row,
    )
    before = [len(k.signatures) for k in kernels]
    t = np.arange(1, 31) * 0.1
    predictions = Predictions(t, np.array([[1020.0], [1050.0]]) + 30.0 * t, np.array([[2.0], [-2.0]]) * np.ones_like(t))
    irp = IRP(1000.0 + np.arange(0.0, 400.0, 2.0), np.zeros(200))
    result = planner.plan(FrenetState(1000.0, 40.0, 0.0, 0.3, 0.0, 0.0), predictions, irp, w_strat=10.0)
    assert result.counts.feasible > 0
    assert [len(k.signatures) for k in kernels] == before


def test_compiled_feasibility_is_from_violations():
    """fused.feasibility_of against feasibility.from_violations: the same mask, violations (bits, NaN and -0.0
    included) and counts, on random signed check values around 0 and the bounds tolerance."""
    from hybrid_planner_ros.planning.feasibility import BOUNDS_TOLERANCE_M, from_violations
    from hybrid_planner_ros.planning.fused import feasibility_of

    rng = np.random.default_rng(11)
    for _ in range(200):
        n = int(rng.integers(1, 400))
        values = [rng.choice([-1.0, -0.0, 0.0, 1.0, BOUNDS_TOLERANCE_M, np.nan], n) * rng.uniform(0.0, 2.0, n) for _ in range(3)]
        values = [np.where(rng.uniform(size=n) < 0.3, v, rng.normal(0.0, 0.05, n)) for v in values]
        got, want = feasibility_of(*values), from_violations(*values)
        assert got.counts == want.counts
        np.testing.assert_array_equal(got.feasible, want.feasible)
        for name in ("curvature_violation", "bounds_violation_m", "acceleration_violation"):
            a, b = getattr(got, name), getattr(want, name)
            np.testing.assert_array_equal(a, b)
            assert np.array_equal(np.signbit(a), np.signbit(b))


@pytest.mark.parametrize("track", ["YasMarina", "Monza"])
def test_compiled_track_hold_is_the_numpy_one(track):
    """fused.track_hold_offsets against planner.track_hold_alternative, bit for bit, on opponents anywhere on the
    lap (any lap copy, across the line) with offsets from 0 to beyond the share's full weight."""
    from hybrid_planner_ros.planning.fused import track_hold_offsets
    from hybrid_planner_ros.planning.planner import track_hold_alternative

    ref = cached_reference(track)
    w_left, w_right = ref.kernel_tables(("w_left_m", "w_right_m"))
    rng = np.random.default_rng(5)
    for _ in range(200):
        n_opp, n_t = int(rng.integers(1, 5)), int(rng.integers(1, 31))
        s = rng.uniform(-ref.length_m, 2.0 * ref.length_m, (n_opp, 1)) + np.cumsum(rng.uniform(0.0, 9.0, (n_opp, n_t)), axis=1)
        d = rng.uniform(-8.0, 8.0, (n_opp, n_t))
        offset = float(rng.uniform(0.1, 6.0))
        np.testing.assert_array_equal(track_hold_offsets(s, d, offset, w_left, w_right, ref.length_m), track_hold_alternative(ref, s, d, offset))
