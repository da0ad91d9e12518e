"""Core simulator: rectangle geometry, single-track model, tracking, collision modes, scenarios, episodes."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import NUMPY_FLOAT64_IS_LIBM

from hybrid_planner_ros.planning.types import FrenetState
from hybrid_planner_ros.sim import (
    AgentStates,
    BaselinePolicyFactory,
    BicycleParams,
    CollisionMode,
    ConstantSpeedPolicy,
    ControllerConfig,
    RandomSettings,
    Scenario,
    SimConfig,
    Simulator,
    TrackingMode,
    Trajectory,
    TrajectoryBatch,
    cached_reference,
    find_hairpin,
    find_main_straight,
    initial_agent_states,
    penetration_depth,
    randomized_scenarios,
    ranks,
    rear_axle,
    rectangle_clearance,
    rectangle_corners,
    run_episodes,
    separating_axis_overlap,
    step_bicycle,
    t1_defence,
    t5_defence,
    tracking_commands,
)
from hybrid_planner_ros.laps import wrap_gap
from hybrid_planner_ros.vehicle import ConfigError

L, W = 5.2, 1.9


def overlap(xb, yb, yawb, xa=0.0, ya=0.0, yawa=0.0):
    return float(separating_axis_overlap(xa, ya, yawa, xb, yb, yawb, L, W)[0])


# -- geometry ---------------------------------------------------------------------------------------------


def test_axis_aligned_overlap_is_the_penetration_depth():
    assert overlap(4.0, 0.0, 0.0) == pytest.approx(1.2)  # 5.2 - 4.0 along x
    assert overlap(0.0, 1.5, 0.0) == pytest.approx(0.4)  # 1.9 - 1.5 along y
    assert overlap(4.0, 1.0, 0.0) == pytest.approx(0.9)  # the smaller of 1.2 and 0.9
    assert float(penetration_depth(0, 0, 0, 4.0, 0, 0, L, W)[0]) == pytest.approx(1.2)


def test_touching_is_not_a_collision():
    assert overlap(5.2, 0.0, 0.0) == pytest.approx(0.0, abs=1e-12)
    assert not overlap(5.2, 0.0, 0.0) > 1e-12
    assert float(rectangle_clearance(0, 0, 0, 5.2, 0, 0, L, W)[0]) == pytest.approx(0.0, abs=1e-12)


def test_separated_gap_and_clearance():
    assert overlap(10.0, 0.0, 0.0) == pytest.approx(-4.8)
    assert float(rectangle_clearance(0, 0, 0, 10.0, 0, 0, L, W)[0]) == pytest.approx(4.8)
    # diagonal offset: the nearest features are two corners
    assert float(rectangle_clearance(0, 0, 0, 8.2, 4.9, 0, L, W)[0]) == pytest.approx(math.hypot(3.0, 3.0))


def test_identical_rectangles_overlap_by_the_width():
    assert overlap(0.0, 0.0, 0.0) == pytest.approx(W)
    assert overlap(0.0, 0.0, math.pi) == pytest.approx(W)


def test_rotated_45_degrees_needs_the_other_cars_axes():
    # B rotated 45 deg at (x, 0): on A's x-axis the projections overlap up to x = 2.6 + 3.55 / sqrt(2) = 5.11,
    # but B's own y-axis separates them beyond x = (3.55 / sqrt(2) + 0.95) * sqrt(2) = 4.894.
    q = math.pi / 4.0
    assert overlap(5.0, 0.0, q) < 0.0
    assert float(rectangle_clearance(0, 0, 0, 5.0, 0, q, L, W)[0]) > 0.0
    depth = overlap(4.8, 0.0, q)
    assert depth == pytest.approx((3.55 / math.sqrt(2) + 0.95) - 4.8 / math.sqrt(2))
    assert float(rectangle_clearance(0, 0, 0, 4.8, 0, q, L, W)[0]) == 0.0


def _intersection_area(subject, clip):
    """Area of the intersection of two convex counter-clockwise polygons (Sutherland-Hodgman clipping)."""

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    poly = [tuple(p) for p in subject]
    for k in range(len(clip)):
        a, b = clip[k], clip[(k + 1) % len(clip)]
        out = []
        for m in range(len(poly)):
            p, q = poly[m], poly[(m + 1) % len(poly)]
            inside_p, inside_q = cross(a, b, p) >= 0, cross(a, b, q) >= 0
            if inside_p:
                out.append(p)
            if inside_p != inside_q:
                cp, cq = cross(a, b, p), cross(a, b, q)
                u = cp / (cp - cq)
                out.append((p[0] + u * (q[0] - p[0]), p[1] + u * (q[1] - p[1])))
        poly = out
        if not poly:
            return 0.0
    xs, ys = np.array(poly).T
    return 0.5 * abs(np.dot(xs, np.roll(ys, -1)) - np.dot(ys, np.roll(xs, -1)))


@settings(max_examples=150, deadline=None)
@given(st.floats(-8, 8), st.floats(-8, 8), st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi))
def test_separating_axis_agrees_with_polygon_intersection(x, y, yaw_a, yaw_b):
    ca = rectangle_corners(0.0, 0.0, yaw_a, L, W)[0]
    cb = rectangle_corners(x, y, yaw_b, L, W)[0]
    value = overlap(x, y, yaw_b, yawa=yaw_a)
    if abs(value) < 1e-6:
        return  # touching within rounding: either answer is fine
    assert (value > 0) == (_intersection_area(ca, cb) > 1e-9)
    if value < 0:  # exact clearance equals the distance of densely sampled boundaries (within the sampling)
        u = np.linspace(0.0, 1.0, 200)[:, None]
        pa = np.concatenate([ca[k] + u * (ca[(k + 1) % 4] - ca[k]) for k in range(4)])
        pb = np.concatenate([cb[k] + u * (cb[(k + 1) % 4] - cb[k]) for k in range(4)])
        brute = np.min(np.hypot(*(pa[:, None, :] - pb[None, :, :]).transpose(2, 0, 1)))
        exact = float(rectangle_clearance(0.0, 0.0, yaw_a, x, y, yaw_b, L, W)[0])
        assert exact <= brute + 1e-9 and brute - exact < 0.03
        assert exact >= -value - 1e-9  # the SAT gap is a lower bound


def test_geometry_is_vectorised_over_pairs():
    xb = np.array([4.0, 10.0, 0.0])
    out = separating_axis_overlap(0.0, 0.0, 0.0, xb, 0.0, 0.0, L, W)
    np.testing.assert_allclose(out, [1.2, -4.8, 1.9])
    assert rectangle_corners(xb, 0.0, 0.0, L, W).shape == (3, 4, 2)


# -- single-track model -----------------------------------------------------------------------------------


def params():
    return BicycleParams(
        wheelbase_m=3.1, rear_axle_to_centre_m=1.55, max_steer_rad=0.35, max_steer_rate_radps=1.0, ax_max_mps2=12.0, ax_min_mps2=-18.0, v_max_mps=80.0
    )


def states(x=0.0, y=0.0, yaw=0.0, v=20.0, steer=0.0):
    one = lambda value: np.array([value], dtype=float)  # noqa: E731
    return AgentStates(one(x), one(y), one(yaw), one(v), one(0.0), one(steer))


def test_straight_line_at_constant_speed():
    s = states(x=1.0, y=2.0, yaw=math.radians(30.0), v=20.0)
    for _ in range(100):
        s = step_bicycle(s, 0.0, 0.0, params(), 0.05)
    assert s.x_m[0] == pytest.approx(1.0 + 100.0 * math.cos(math.radians(30.0)))
    assert s.y_m[0] == pytest.approx(2.0 + 100.0 * math.sin(math.radians(30.0)))
    assert s.yaw_rad[0] == pytest.approx(math.radians(30.0)) and s.v_mps[0] == 20.0


def test_constant_steering_circle_radius():
    p, delta = params(), 0.1
    radius = p.wheelbase_m / math.tan(delta)
    s = states(v=10.0, steer=delta)
    rx0, ry0 = rear_axle(s, p)
    centre = np.array([rx0[0], ry0[0] + radius])  # left turn: centre to the left of the rear axle
    rear_r, centre_r = [], []
    for _ in range(400):  # 200 m, more than one lap of the 31 m circle
        s = step_bicycle(s, delta, 0.0, p, 0.05)
        rx, ry = rear_axle(s, p)
        rear_r.append(math.hypot(rx[0] - centre[0], ry[0] - centre[1]))
        centre_r.append(math.hypot(s.x_m[0] - centre[0], s.y_m[0] - centre[1]))
    np.testing.assert_allclose(rear_r, radius, rtol=1e-9)
    np.testing.assert_allclose(centre_r, math.hypot(radius, p.rear_axle_to_centre_m), rtol=1e-9)
    # yaw rate v cos(beta) tan(delta) / L (v at the centre; v cos(beta) is the rear axle's speed)
    beta = math.atan(p.rear_axle_to_centre_m * math.tan(delta) / p.wheelbase_m)
    yaw_rate = 10.0 * math.cos(beta) * math.tan(delta) / p.wheelbase_m
    assert step_bicycle(states(v=10.0, steer=delta), delta, 0.0, p, 0.05).yaw_rad[0] == pytest.approx(0.05 * yaw_rate)


def test_steering_and_acceleration_limits():
    p = params()
    s = step_bicycle(states(), 0.3, 100.0, p, 0.05)
    assert s.steer_rad[0] == pytest.approx(0.05) and s.a_mps2[0] == pytest.approx(12.0)
    for _ in range(20):
        s = step_bicycle(s, 1.0, -100.0, p, 0.05)
    assert s.steer_rad[0] == pytest.approx(0.35)
    slow = step_bicycle(states(v=0.5), 0.0, -100.0, p, 0.05)
    assert slow.v_mps[0] == 0.0 and slow.a_mps2[0] == pytest.approx(-10.0)
    with pytest.raises(ValueError):
        step_bicycle(states(), np.nan, 0.0, p, 0.05)


# -- tracking controller ----------------------------------------------------------------------------------


def _track(trajectory: Trajectory, s: AgentStates, seconds: float, dt: float = 0.05):
    p, cfg = params(), ControllerConfig()
    batch = TrajectoryBatch.stack([trajectory])
    out = []
    for k in range(int(round(seconds / dt))):
        steer, accel = tracking_commands(s, batch, np.array([k * dt]), p, cfg, dt)
        s = step_bicycle(s, steer, accel, p, dt)
        out.append(s)
    return out


def test_tracks_a_straight_path():
    t = np.linspace(0.0, 10.0, 101)
    v = 30.0 + 1.0 * t
    x = 30.0 * t + 0.5 * t**2
    traj = Trajectory(t, x, np.zeros_like(t), np.zeros_like(t), v, np.ones_like(t))
    hist = _track(traj, states(x=0.0, y=0.5, yaw=0.02, v=30.0), 8.0)
    final = hist[-1]
    assert abs(final.y_m[0]) < 0.02 and abs(final.yaw_rad[0]) < 0.005
    assert final.v_mps[0] == pytest.approx(38.0, abs=0.05)
    assert final.x_m[0] == pytest.approx(30.0 * 8.0 + 0.5 * 64.0, abs=0.5)
    assert max(abs(h.y_m[0]) for h in hist) <= 0.5 + 1e-9  # no overshoot beyond the start offset


def test_tracks_a_curve():
    radius, v = 100.0, 20.0
    t = np.linspace(0.0, 12.0, 241)
    phi = v * t / radius
    traj = Trajectory(t, radius * np.sin(phi), radius * (1.0 - np.cos(phi)), phi, np.full_like(t, v), np.zeros_like(t))
    steer0 = math.atan(3.1 / radius)
    hist = _track(traj, states(v=v, steer=steer0), 10.0)
    errors = [abs(math.hypot(h.x_m[0], h.y_m[0] - radius) - radius) for h in hist]
    assert max(errors) < 0.1
    assert hist[-1].v_mps[0] == pytest.approx(v, abs=1e-6)


# -- simulator: collision modes, off-track, determinism -----------------------------------------------------


def _two_cars(ref, gap_m, speed_rear, speed_front, d_front=0.0, duration_s=1.0):
    start, _ = find_main_straight(ref)
    s0 = start + 100.0
    return Scenario(
        "pair",
        ref.name,
        ("ego", "front"),
        (FrenetState(s0, speed_rear, 0, 0, 0, 0), FrenetState(s0 + gap_m, speed_front, 0, d_front, 0, 0)),
        duration_s,
        (1.0, 1.0),
    )


def test_data_generation_penalty_slows_the_rear_car_more(ref, vehicle):
    scenario = _two_cars(ref, 4.0, 30.0, 30.0)
    policies = [ConstantSpeedPolicy(ref), ConstantSpeedPolicy(ref)]
    cfg = SimConfig(tracking=TrackingMode.IDEAL, collision_mode=CollisionMode.DATA_GENERATION)
    sim = Simulator(ref, vehicle, scenario, policies, cfg)
    sim.step()
    c = float(separating_axis_overlap(*sim._pair_poses(), L, W)[0])
    assert c == pytest.approx(1.2, abs=0.02)
    v_rear, v_front = sim.states.v_mps
    assert v_rear == pytest.approx(30.0 * math.exp(-20.0 * c), rel=1e-6)
    assert v_front == pytest.approx(30.0 * math.exp(-5.0 * c), rel=1e-6)
    assert v_rear < v_front
    assert sim.ego_collision_events == 1


def test_evaluation_mode_records_and_keeps_going(ref, vehicle):
    scenario = _two_cars(ref, 4.0, 30.0, 30.0, duration_s=1.0)
    res = Simulator(ref, vehicle, scenario, [ConstantSpeedPolicy(ref)] * 2, SimConfig(tracking=TrackingMode.IDEAL)).run()
    m = res.metrics
    assert m.ego_collided and m.ego_collision_events == 1 and m.collision_events == (1, 1)  # one contact, held
    assert m.progress_m[0] == pytest.approx(30.0, abs=0.5) and m.progress_m[1] == pytest.approx(30.0, abs=0.5)
    assert m.min_clearance_m == 0.0 and m.max_penetration_m == pytest.approx(1.2, abs=0.05)
    assert m.delta_position == 0 and m.start_rank == 1


def test_offtrack_car_is_clamped_and_counted(ref, vehicle):
    start, _ = find_main_straight(ref)
    s0 = start + 100.0
    left = float(ref.interp(ref.w_left_m, np.array([s0]))[0])
    # drifting outwards at 3 m/s from 0.5 m inside the left edge
    scenario = Scenario("drift", ref.name, ("ego",), (FrenetState(s0, 30.0, 0, left - 0.5, 3.0, 0),), 1.0, (1.0,))

    def straight_ahead(i, obs):  # keep the current heading and speed
        t = np.linspace(0.0, 3.0, 31)
        x = obs.x_m[i] + obs.v_mps[i] * t * math.cos(obs.yaw_rad[i])
        y = obs.y_m[i] + obs.v_mps[i] * t * math.sin(obs.yaw_rad[i])
        return Trajectory(t, x, y, np.full_like(t, obs.yaw_rad[i]), np.full_like(t, obs.v_mps[i]), np.zeros_like(t))

    sim = Simulator(ref, vehicle, scenario, [straight_ahead], SimConfig(tracking=TrackingMode.IDEAL, record_log=True))
    res = sim.run()
    assert res.metrics.offtrack_events == (1,)
    w_left = ref.interp(ref.w_left_m, res.log.s_m[:, 0])
    assert np.all(res.log.d_m[:, 0] <= w_left + 1e-9)
    assert res.log.v_mps[-1, 0] < 30.0


def test_same_seed_same_metrics_different_seed_differs(vehicle, ref):
    cfg = SimConfig()
    a = randomized_scenarios(ref, vehicle, RandomSettings(n_episodes=2, duration_s=1.0, seed=3))
    b = randomized_scenarios(ref, vehicle, RandomSettings(n_episodes=2, duration_s=1.0, seed=3))
    c = randomized_scenarios(ref, vehicle, RandomSettings(n_episodes=2, duration_s=1.0, seed=4))
    assert a == b and a != c
    factory = BaselinePolicyFactory()
    first = [r.metrics for r in run_episodes(a, factory, cfg, workers=1, seed=3)]
    again = [r.metrics for r in run_episodes(b, factory, cfg, workers=2, seed=3)]  # and any worker count
    other = [r.metrics for r in run_episodes(c, factory, cfg, workers=1, seed=4)]
    assert first == again
    assert first != other


def test_config_validation():
    with pytest.raises(ConfigError):
        SimConfig(dt_s=0.05, replan_period_s=0.12)
    with pytest.raises(ConfigError):
        SimConfig(tracking="teleport")
    assert SimConfig(tracking="ideal").tracking is TrackingMode.IDEAL and SimConfig().replan_steps == 2


def test_the_simulators_own_cars_drive_the_published_planner_without_the_egos_contact_check():
    from hybrid_planner_ros.planning.config import load_planner_config
    from hybrid_planner_ros.sim.config import load_sim_config, opponent_planner_config

    ego = load_planner_config()
    assert ego.collision_horizon_s > 0.0  # the shipped ego checks contacts
    shipped = load_sim_config()
    assert shipped == SimConfig()  # config/sim.yaml writes the dataclass defaults
    opponents = opponent_planner_config(ego, shipped)
    assert opponents.collision_horizon_s == opponents.collision_hold_offset_m == opponents.collision_rejoin_time_s == 0.0
    assert opponents.evasive_lateral_s == 0.0 < ego.evasive_lateral_s
    ego_only = {
        "collision_horizon_s": ego.collision_horizon_s,
        "collision_hold_offset_m": ego.collision_hold_offset_m,
        "evasive_lateral_s": ego.evasive_lateral_s,
        "collision_heading_footprint": ego.collision_heading_footprint,
        "collision_latest_contact": ego.collision_latest_contact,
        "evasive_brake_decel_mps2": ego.evasive_brake_decel_mps2,
        "fallback_keep_clear": ego.fallback_keep_clear,
    }
    assert ego.collision_latest_contact and not opponents.collision_latest_contact
    assert ego.evasive_brake_decel_mps2 > 0.0 == opponents.evasive_brake_decel_mps2
    assert ego.fallback_keep_clear and not opponents.fallback_keep_clear
    assert replace(opponents, **ego_only) == ego
    # a key of the file is laid over the defaults; the order of the pairs does not matter
    body = {"opponent_planner_w_proximity": 100.0}
    own = SimConfig.from_mapping(body)
    assert dict(own.opponent_planner) == {**dict(shipped.opponent_planner), "w_proximity": 100.0}
    assert opponent_planner_config(ego, own).w_proximity == 100.0
    assert SimConfig(opponent_planner=(("w_raceline", 1.0), ("n_steps", 30))) == SimConfig(opponent_planner=(("n_steps", 30), ("w_raceline", 1.0)))
    with pytest.raises(ConfigError, match="unknown simulator keys"):
        SimConfig.from_mapping({"opponent_planner_no_such_key": 1.0})
    with pytest.raises(ConfigError, match="unknown planner keys"):
        SimConfig(opponent_planner=(("no_such_key", 1.0),))
    with pytest.raises(ConfigError, match="opponent_planner"):
        opponent_planner_config(ego, SimConfig(opponent_planner=(("horizon_s", -1.0),)))


# -- scenarios and episodes ---------------------------------------------------------------------------------


def test_randomized_set_is_balanced_inside_and_apart(ref, vehicle):
    scenarios = randomized_scenarios(ref, vehicle)
    assert len(scenarios) == 200 and all(sc.n_agents == 3 and sc.agent_ids[0] == "ego" for sc in scenarios)
    start_ranks = []
    for sc in scenarios:
        s = np.array([x.s_m for x in sc.initial_states])
        d = np.array([x.d_m for x in sc.initial_states])
        start_ranks.append(int(ranks(wrap_gap(s - s[0], ref.length_m))[0]))
        half = 0.5 * vehicle.width_m
        assert np.all(d <= ref.interp(ref.w_left_m, s) - half) and np.all(-d <= ref.interp(ref.w_right_m, s) - half)
        gaps = np.sort(np.abs(wrap_gap(s[:, None] - s[None, :], ref.length_m))[np.triu_indices(3, 1)])
        assert gaps[0] >= 15.0 - 1e-9
        init = initial_agent_states(ref, sc, vehicle.wheelbase_m)
        i, j = np.triu_indices(3, 1)
        assert np.all(separating_axis_overlap(init.x_m[i], init.y_m[i], init.yaw_rad[i], init.x_m[j], init.y_m[j], init.yaw_rad[j], L, W) < 0)
        v_ref = ref.interp(ref.v_ref_mps, s)
        speeds = np.array([x.s_dot_mps for x in sc.initial_states])
        assert np.all((speeds >= 0.6 * v_ref - 1e-9) & (speeds <= v_ref + 1e-9))
    counts = np.bincount(start_ranks, minlength=3)
    assert sorted(counts.tolist()) == [66, 67, 67]


def test_t1_and_t5_scenarios(ref, vehicle):
    t1 = t1_defence(ref)
    ego, opp = t1.initial_states
    assert (ego.s_dot_mps, opp.s_dot_mps) == (45.0, 50.0) and ego.s_m - opp.s_m == pytest.approx(40.0) and ego.d_m == 0.0
    start, length = find_main_straight(ref)
    assert length > 800.0 and 0.0 <= opp.s_m - start < ego.s_m - start < length
    t5 = t5_defence(ref, vehicle)
    hairpin = find_hairpin(ref)
    ego, opp = t5.initial_states
    assert hairpin.peak_kappa_1pm > 0.05
    assert ego.s_m == pytest.approx(hairpin.braking_m - 25.0) and ego.d_m == 0.0 and ego.s_m > opp.s_m
    assert opp.s_dot_mps > ego.s_dot_mps and np.sign(opp.d_m) == hairpin.direction


@pytest.mark.parametrize("track", ["YasMarina", "Monza"])
def test_the_hairpin_braking_point_is_where_the_car_starts_to_brake(track):
    # Monza's race line sits at v_max for most of its main straight: the braking point is the end of that plateau
    ref = cached_reference(track)
    hairpin = find_hairpin(ref)
    to_apex = np.mod(hairpin.apex_m - hairpin.braking_m, ref.length_m)
    assert 20.0 < to_apex < 400.0
    v = ref.interp(ref.v_ref_mps, np.mod(hairpin.braking_m + np.array([0.0, 10.0, 20.0]), ref.length_m))
    assert v[0] > v[1] > v[2]


def test_short_t1_episode_with_baseline_planners(ref, vehicle):
    scenario = t1_defence(ref)
    scenario = Scenario(scenario.name, scenario.track_name, scenario.agent_ids, scenario.initial_states, 2.0, scenario.p_vel)
    res = Simulator(ref, vehicle, scenario, BaselinePolicyFactory()(scenario), SimConfig(record_log=True)).run()
    m = res.metrics
    assert m.steps == 40 and m.duration_s == pytest.approx(2.0)
    assert 80.0 < m.progress_m[0] < m.progress_m[1] < 130.0  # 45 -> ~55 and 50 -> ~60 m/s over 2 s
    assert m.start_rank == 0 and m.offtrack_events == (0, 0) and not m.ego_collided
    assert 0.0 < m.min_clearance_m < m.min_centre_distance_m <= 40.0 + 1e-9
    assert res.log.x_m.shape == (41, 2)


@pytest.mark.parametrize("tracking", [TrackingMode.KINEMATIC, TrackingMode.IDEAL])
def test_planning_the_others_ahead_drives_the_same_race(ref, vehicle, tracking):
    """plan_ahead (the simulator node plans the other cars while the graph plans the ego): the same trajectories
    and states as step alone, step by step, with the skipped ego planned in the step; with ideal tracking the
    forced replans after a contact or an off-track are planned ahead too."""

    def race(ahead: bool):
        scenario = t1_defence(ref)
        scenario = Scenario(scenario.name, scenario.track_name, scenario.agent_ids, scenario.initial_states, 3.0, scenario.p_vel)
        calls: list[int] = []
        policies = BaselinePolicyFactory()(scenario)
        counted = [lambda i, obs, p=p: (calls.append(i), p(i, obs))[1] for p in policies]
        sim = Simulator(ref, vehicle, scenario, counted, SimConfig(record_log=True, tracking=tracking))
        for _ in range(60):
            if ahead:
                sim.plan_ahead(skip=(0,))
            sim.step()
        return sim, calls

    plain, plain_calls = race(False)
    ahead, ahead_calls = race(True)
    assert sorted(plain_calls) == sorted(ahead_calls) and plain_calls.count(1) == 30  # each plan once, at 10 Hz
    for name in ("x_m", "y_m", "yaw_rad", "v_mps"):
        np.testing.assert_array_equal(getattr(ahead.states, name), getattr(plain.states, name))
    assert ahead.metrics() == plain.metrics()


def test_the_opponents_can_predict_with_their_own_model(monza, vehicle):
    """SimConfig.opponents_prediction: the opponents plan against their own prediction; the ego's is unchanged."""
    from dataclasses import replace

    from hybrid_planner_ros.prediction import load_prediction_config

    # Monza's first chicane, where the race line sweeps across the track: both cars off the line.
    scenario = Scenario(
        "chicane", monza.name, ("ego", "opp1"), (FrenetState(880.0, 15.0, 0, 3.0, 0, 0), FrenetState(900.0, 12.0, 0, -3.0, 0, 0)), 1.0, (1.0, 1.0)
    )
    theirs = replace(load_prediction_config(), track_hold_offset_m=2.0)
    same = Simulator(monza, vehicle, scenario, [ConstantSpeedPolicy(monza)] * 2, SimConfig()).observation()
    own = Simulator(monza, vehicle, scenario, [ConstantSpeedPolicy(monza)] * 2, SimConfig(opponents_prediction=theirs)).observation()
    ego_view, ego_view_before = own.predictions_of_others(0), same.predictions_of_others(0)
    np.testing.assert_array_equal(ego_view.d_m, ego_view_before.d_m)
    opp_view, opp_view_before = own.predictions_of_others(1), same.predictions_of_others(1)
    np.testing.assert_array_equal(opp_view.s_m, opp_view_before.s_m)
    assert np.max(np.abs(opp_view.d_m - opp_view_before.d_m)) > 0.3  # the ego predicted to hold its place on the track


def test_opponents_prediction_keys_give_the_opponents_their_own_prediction(monza, vehicle, tmp_path):
    """config/sim.yaml's opponents_prediction_* keys: the opponents' own prediction, the shared one with these
    keys laid over it; the ego's stays the shared one. With the follow gap, the car ahead no longer predicts
    the car closing from behind in its lane to drive through it."""
    from dataclasses import replace

    from hybrid_planner_ros.prediction import load_prediction_config
    from hybrid_planner_ros.sim.config import load_sim_config

    # shipped: the opponents predict as the ego does, less the ego's braking part
    assert load_sim_config().opponents_prediction == replace(load_prediction_config(), brake_hold_s=0.0)
    file = tmp_path / "sim.yaml"
    file.write_text("simulator:\n  prediction_horizon_s: 3.0\n  opponents_prediction_follow_gap_m: 8.0\n")
    config = load_sim_config(file)
    assert config.prediction == load_prediction_config()
    assert config.opponents_prediction == replace(load_prediction_config(), follow_gap_m=8.0, brake_hold_s=0.0)
    file.write_text("simulator:\n  prediction_brake_hold_s: 0.0\n")  # no part of the ego's own left: one prediction for all
    assert load_sim_config(file).opponents_prediction is None
    file.write_text("simulator:\n  opponents_prediction_follow_gap_m: -1.0\n")
    with pytest.raises(ConfigError, match="sim.yaml"):
        load_sim_config(file)
    with pytest.raises(ConfigError, match="unknown simulator keys"):
        SimConfig.from_mapping({"opponents_prediction_no_such_key": 1.0})
    # The ego 20 m behind the opponent on Monza's main straight, closing at 20 m/s, both on the race line.
    scenario = Scenario(
        "closing", monza.name, ("ego", "opp1"), (FrenetState(100.0, 60.0, 0, 0, 0, 0), FrenetState(120.0, 40.0, 0, 0, 0, 0)), 1.0, (1.0, 1.0)
    )
    observation = Simulator(monza, vehicle, scenario, [ConstantSpeedPolicy(monza)] * 2, config).observation()
    opponent_own = observation.predictions_of_others(0).s_m[0]  # the opponent as the ego predicts it
    ego_as_opponent_sees = observation.predictions_of_others(1).s_m[0]
    ego_as_ego_predicts = observation.prediction.s_m[0]
    assert np.all(ego_as_opponent_sees <= opponent_own - 8.0 + 1e-9)  # stays behind, 8 m or more
    assert ego_as_ego_predicts[-1] > opponent_own[-1]  # the shared prediction drives it through


def test_an_outside_command_drives_the_ego_and_track_one_is_the_simulators_law(ref, vehicle):
    """Simulator.step(ego_command): the ego drives the given steering and acceleration (a controller node
    outside the simulator); with the simulator's own law computed by track_one for the ego, the episode is
    the one the simulator drives itself."""
    from dataclasses import replace

    from hybrid_planner_ros.sim.config import TrackingMode
    from hybrid_planner_ros.sim.controller import track_one

    scenario = t1_defence(ref)
    scenario = Scenario(scenario.name, scenario.track_name, scenario.agent_ids, scenario.initial_states, 1.0, scenario.p_vel)
    own = Simulator(ref, vehicle, scenario, BaselinePolicyFactory()(scenario), SimConfig())
    outside = Simulator(ref, vehicle, scenario, BaselinePolicyFactory()(scenario), SimConfig())
    for _ in range(20):
        own.step()
        if outside.step_count % outside.config.replan_steps == 0:
            outside._replan(np.ones(scenario.n_agents, dtype=bool))  # the plan the command follows, as step() would make it
        traj = outside._trajectories[0]
        st = outside.states
        steer, accel, _ = track_one(
            traj,
            st.x_m[0],
            st.y_m[0],
            st.yaw_rad[0],
            st.v_mps[0],
            outside.time_s - outside._plan_time_s[0],
            outside.params,
            outside.config.controller,
            outside.config.dt_s,
        )
        outside._force_replan[:] = False
        outside.step(ego_command=(steer, accel))
    np.testing.assert_allclose(outside.states.x_m, own.states.x_m, atol=1e-9)
    np.testing.assert_allclose(outside.states.v_mps, own.states.v_mps, atol=1e-9)
    braked = Simulator(ref, vehicle, scenario, BaselinePolicyFactory()(scenario), SimConfig())
    v0 = braked.states.v_mps[0]
    braked.step(ego_command=(0.0, -8.0))
    assert braked.states.v_mps[0] == pytest.approx(v0 - 8.0 * braked.config.dt_s)
    ideal = Simulator(ref, vehicle, scenario, BaselinePolicyFactory()(scenario), replace(SimConfig(), tracking=TrackingMode.IDEAL))
    with pytest.raises(ValueError, match="kinematic"):
        ideal.step(ego_command=(0.0, 0.0))


def test_the_cars_of_the_published_planner_predict_a_braking_car_without_the_egos_braking_part(ref, vehicle):
    """The shipped ego keeps a braking car braking in its prediction (brake_hold_s); the simulated opponents do
    not, and as_published_planner (the studies' baseline row, data generation) gives every car theirs."""
    from hybrid_planner_ros.sim.config import as_published_planner, load_sim_config

    shipped = load_sim_config()
    assert shipped.prediction.brake_hold_s > 0.0 and shipped.opponents_prediction is not None
    assert shipped.opponents_prediction.brake_hold_s == 0.0
    published = as_published_planner(shipped)
    assert published.prediction == shipped.opponents_prediction and published.opponents_prediction is None
    assert as_published_planner(published) == published
    # Both cars at 50 m/s, braking at 8 m/s^2, 40 m apart.
    scenario = Scenario(
        "braking", ref.name, ("ego", "opp1"), (FrenetState(100.0, 50.0, -8.0, 0, 0, 0), FrenetState(140.0, 50.0, -8.0, 0, 0, 0)), 1.0, (1.0, 1.0)
    )
    ours = Simulator(ref, vehicle, scenario, [ConstantSpeedPolicy(ref)] * 2, shipped).observation()
    theirs = Simulator(ref, vehicle, scenario, [ConstantSpeedPolicy(ref)] * 2, published).observation()
    assert ours.s_ddot_mps2[1] < 0.0
    # the shipped ego predicts the braking car ahead no further on than the published planner's cars do
    ego_view, ego_view_published = ours.predictions_of_others(0).s_m[0], theirs.predictions_of_others(0).s_m[0]
    assert np.all(ego_view <= ego_view_published + 1e-9) and ego_view[-1] < ego_view_published[-1] - 1.0
    # the opponent's view of the ego is the same in both
    np.testing.assert_array_equal(ours.predictions_of_others(1).s_m, theirs.predictions_of_others(1).s_m)


def assert_same_values(expected, got):
    """The same bits where numpy's trigonometry is libm's (this project's host), 2 ulp elsewhere."""
    for e, g in zip(expected, got):
        if NUMPY_FLOAT64_IS_LIBM:
            assert np.array_equal(e, g), (e, g)
        else:
            np.testing.assert_array_max_ulp(e, g, maxulp=2)


@pytest.mark.parametrize("track", ["YasMarina", "Monza"])
def test_the_compiled_tracking_and_bicycle_step_are_the_numpy_ones(vehicle, track):
    """sim.kernels against tracking_commands' and step_bicycle's numpy formulation (compiled=False), the
    reference: every step of a random episode on each track, then random commands at and past the limits, a
    straight wheel (np.sinc's zero), standing cars and headings at +-pi."""
    ref = cached_reference(track)
    scenario = randomized_scenarios(ref, vehicle, RandomSettings(n_episodes=1, duration_s=4.0, seed=3))[0]
    sim = Simulator(ref, vehicle, scenario, BaselinePolicyFactory()(scenario), SimConfig(), 3)
    params, controller, dt = sim.params, sim.config.controller, sim.config.dt_s
    rng = np.random.default_rng(4)
    fields = ("x_m", "y_m", "yaw_rad", "v_mps", "a_mps2", "steer_rad")
    for _ in range(80):
        due = sim._due()
        if due.any():
            sim._replan(due)
        elapsed = sim.time_s - sim._plan_time_s
        for elapsed_case in (elapsed, elapsed + rng.uniform(-0.2, 3.5, elapsed.shape)):  # before the plan and past its end too
            commands = tracking_commands(sim.states, sim._batch, elapsed_case, params, controller, dt)
            assert_same_values(tracking_commands(sim.states, sim._batch, elapsed_case, params, controller, dt, compiled=False), commands)
        n = sim.states.n_agents
        states = replace(
            sim.states,
            yaw_rad=rng.choice([np.pi, -np.pi, 0.0, rng.uniform(-np.pi, np.pi)], n),
            v_mps=rng.choice([0.0, params.v_max_mps, rng.uniform(0.0, 90.0)], n),
            steer_rad=rng.uniform(-params.max_steer_rad, params.max_steer_rad, n),
        )
        steer = rng.choice([0.0, 2.0 * params.max_steer_rad, -2.0 * params.max_steer_rad, rng.normal() * 0.1], n)
        accel = rng.choice([0.0, 3.0 * params.ax_min_mps2, 3.0 * params.ax_max_mps2, rng.normal() * 5.0], n)
        for cars, steer_cmd, accel_cmd in ((sim.states, *commands), (states, steer, accel), (replace(states, steer_rad=np.zeros(n)), 0.0, accel)):
            ours = step_bicycle(cars, steer_cmd, accel_cmd, params, dt)
            reference = step_bicycle(cars, steer_cmd, accel_cmd, params, dt, compiled=False)
            assert_same_values([getattr(reference, f) for f in fields], [getattr(ours, f) for f in fields])
        sim._ahead = None
        sim.step()


def test_a_plans_trajectory_by_the_compiled_rows_is_the_numpy_one(ref, vehicle):
    """Trajectory.from_plan's compiled rows (sim.kernels.trajectory_rows) against its numpy formulation, the
    reference, bit for bit: the plans of a random episode, then the same plans across the lap's end and with
    headings that jump by pi and more (np.unwrap's boundary rule), from starts at -0.0."""
    from hybrid_planner_ros.planning import SamplingPlanner, load_planner_config

    planner = SamplingPlanner.create(ref, vehicle, load_planner_config())
    scenario = randomized_scenarios(ref, vehicle, RandomSettings(n_episodes=1, duration_s=2.0, seed=5))[0]
    sim = Simulator(ref, vehicle, scenario, BaselinePolicyFactory()(scenario), SimConfig(), 5)
    rng = np.random.default_rng(6)
    names = ("t_s", "x_m", "y_m", "yaw_rad", "v_mps", "a_mps2", "s_m", "s_dot_mps", "s_ddot_mps2", "d_m", "d_dot_mps", "d_ddot_mps2")
    for _ in range(20):
        obs = sim.observation()
        for i in range(scenario.n_agents):
            plan = planner.plan(obs.frenet_state(i))
            jumps = replace(plan, yaw_rad=plan.yaw_rad + np.pi * rng.integers(-3, 4, plan.yaw_rad.size))
            shifted = replace(plan, s_m=np.mod(plan.s_m + ref.length_m - plan.s_m[5], ref.length_m))
            for case, yaw0 in ((plan, float(obs.yaw_rad[i])), (jumps, -0.0), (shifted, np.pi)):
                pose = (float(obs.x_m[i]), float(obs.y_m[i]), yaw0, float(obs.v_mps[i]), float(obs.a_mps2[i]), ref.length_m)
                ours = Trajectory.from_plan(case, obs.frenet_state(i), *pose)
                reference = Trajectory.from_plan(case, obs.frenet_state(i), *pose, compiled=False)
                for name in names:
                    assert np.array_equal(getattr(ours, name), getattr(reference, name)), name
                    assert np.array_equal(np.signbit(getattr(ours, name)), np.signbit(getattr(reference, name))), name
        sim.step()
    # The rows' one-array checks name the field at fault, as the constructor's do.
    rows = np.vstack([getattr(ours, name) for name in names])
    rows[4, 3] = np.nan
    with pytest.raises(ValueError, match="Trajectory.v_mps"):
        Trajectory._of_rows(rows)
    rows[4, 3], rows[0, 2] = 1.0, rows[0, 1]
    with pytest.raises(ValueError, match="strictly increasing"):
        Trajectory._of_rows(rows)
