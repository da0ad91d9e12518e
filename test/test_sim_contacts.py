"""The simulator's record of new ego contacts (sim/contacts.py): one event per counted contact, the right
geometry and closing speeds, and no effect on anything the episode computes."""

import json
import math

import numpy as np
import pytest

from hybrid_planner_ros.planning.types import FrenetState
from hybrid_planner_ros.sim import (
    CONTACT_LOOKBACK_S,
    BaselinePolicyFactory,
    ConstantSpeedPolicy,
    ContactEvent,
    Scenario,
    SimConfig,
    Simulator,
    TrackingMode,
    find_main_straight,
    randomized_scenarios,
)


def _pair(ref, gap_m, v_rear, v_front, d_front=0.0, duration_s=1.0, names=("ego", "front")):
    start, _ = find_main_straight(ref)
    s0 = start + 100.0
    return Scenario(
        "pair", ref.name, names, (FrenetState(s0, v_rear, 0, 0, 0, 0), FrenetState(s0 + gap_m, v_front, 0, d_front, 0, 0)), duration_s, (1.0, 1.0)
    )


def test_a_rear_end_by_the_ego_is_recorded_once_with_gap_and_closing_speed(ref, vehicle):
    # ego 10 m/s faster, 7 m behind (2 m between the bumpers): contact within 0.2-0.25 s, then held
    scenario = _pair(ref, 7.2, 40.0, 30.0)
    res = Simulator(ref, vehicle, scenario, [ConstantSpeedPolicy(ref)] * 2, SimConfig(tracking=TrackingMode.IDEAL)).run()
    assert res.metrics.ego_collision_events == 1 and len(res.contacts) == 1
    c = res.contacts[0]
    assert c.other_index == 1
    assert 0.2 - 1e-9 <= c.t_s <= 0.25 + 1e-9
    assert 0.0 < c.gap_m < vehicle.length_m and c.closing_s_mps == pytest.approx(10.0, abs=0.2)
    assert abs(c.lateral_offset_m) < 1e-6 and abs(c.closing_d_mps) < 1e-6
    assert c.ego_v_mps == pytest.approx(40.0, abs=0.5) and c.other_v_mps == pytest.approx(30.0, abs=0.5)
    assert 0.0 < c.overlap_m < 0.5 and abs(c.ego_yaw_rel_rad) < 0.02
    assert c.lookback_s == pytest.approx(c.t_s)  # the episode is younger than the lookback window
    assert c.other_s_m - c.ego_s_m == pytest.approx(c.gap_m, abs=1e-6)


def test_the_car_behind_hitting_the_ego_gives_a_negative_gap(ref, vehicle):
    # agent 0 (the ego) is in front here: the car behind runs into it
    start, _ = find_main_straight(ref)
    s0 = start + 100.0
    scenario = Scenario(
        "pair", ref.name, ("ego", "rear"), (FrenetState(s0 + 7.2, 30.0, 0, 0, 0, 0), FrenetState(s0, 40.0, 0, 0, 0, 0)), 1.0, (1.0, 1.0)
    )
    res = Simulator(ref, vehicle, scenario, [ConstantSpeedPolicy(ref)] * 2, SimConfig(tracking=TrackingMode.IDEAL)).run()
    (c,) = res.contacts
    assert c.gap_m < 0.0 and c.closing_s_mps == pytest.approx(10.0, abs=0.2)


def test_events_match_the_counted_contacts_on_real_episodes_and_change_nothing(ref, vehicle, monkeypatch):
    """Baseline planners on randomized episodes: as many events as ego contacts, each at a step where the
    cars just began to overlap; with the recording switched off the metrics and the log are identical."""
    scenarios = randomized_scenarios(ref, vehicle)
    config = SimConfig(record_log=True)
    picked = []
    for scenario in scenarios[:40]:
        res = Simulator(ref, vehicle, scenario, BaselinePolicyFactory()(scenario), config, seed=5).run()
        if res.metrics.ego_collision_events:
            picked.append((scenario, res))
        if len(picked) == 2:
            break
    assert picked, "no ego contact in the first 40 randomized episodes of 30 s"
    for scenario, res in picked:
        assert len(res.contacts) == res.metrics.ego_collision_events
        assert [c.t_s for c in res.contacts] == sorted(c.t_s for c in res.contacts)
        log = res.log
        for c in res.contacts:
            k = int(round(c.t_s / config.dt_s))
            assert log.s_m[k, 0] == pytest.approx(c.ego_s_m) and log.d_m[k, c.other_index] == pytest.approx(c.other_d_m)
            assert log.x_m[k, 0] == pytest.approx(c.ego_x_m) and log.v_mps[k, 0] == pytest.approx(c.ego_v_mps)
            back = k - int(round(c.lookback_s / config.dt_s))
            assert c.lookback_s <= CONTACT_LOOKBACK_S + 1e-9
            assert c.ego_d_change_m == pytest.approx(log.d_m[k, 0] - log.d_m[back, 0])
            assert c.other_d_change_m == pytest.approx(log.d_m[k, c.other_index] - log.d_m[back, c.other_index])
            assert c.overlap_m > 0.0
        json.dumps([c.as_dict() for c in res.contacts], allow_nan=False)
        assert [ContactEvent.from_dict(c.as_dict()).t_s for c in res.contacts] == [round(c.t_s, 4) for c in res.contacts]
    monkeypatch.setattr(Simulator, "_record_contacts", lambda self, others, overlap: None)
    for scenario, res in picked:
        plain = Simulator(ref, vehicle, scenario, BaselinePolicyFactory()(scenario), config, seed=5).run()
        assert plain.contacts == () and plain.metrics == res.metrics
        for name in ("t_s", "x_m", "y_m", "yaw_rad", "v_mps", "s_m", "d_m", "progress_m"):
            assert np.array_equal(getattr(plain.log, name), getattr(res.log, name)), name


def test_lateral_moves_over_the_lookback_are_each_cars_own(ref, vehicle):
    """A car that drifts left at 2 m/s into a car alongside: its d_change is 2 m/s x the lookback, the
    other's 0, and the lateral offset closes at 2 m/s."""
    start, _ = find_main_straight(ref)
    s0 = start + 100.0

    class Drift:
        def __init__(self, rate):
            self.rate = rate

        def __call__(self, agent_index, obs):
            tr = ConstantSpeedPolicy(ref)(agent_index, obs)
            d = tr.d_m + self.rate * tr.t_s
            x, y = ref.to_cartesian(tr.s_m, d)
            from dataclasses import replace

            return replace(tr, x_m=x, y_m=y, d_m=d, d_dot_mps=np.full_like(d, self.rate))

    scenario = Scenario(
        "side", ref.name, ("ego", "other"), (FrenetState(s0, 30.0, 0, 0.0, 0, 0), FrenetState(s0 + 1.0, 30.0, 0, 3.53, 0, 0)), 2.0, (1.0, 1.0)
    )
    res = Simulator(ref, vehicle, scenario, [Drift(2.0), ConstantSpeedPolicy(ref)], SimConfig(tracking=TrackingMode.IDEAL)).run()
    (c,) = res.contacts
    assert c.t_s > CONTACT_LOOKBACK_S  # (3.53 - 1.9) m at 2 m/s: at 0.85 s
    assert c.ego_d_change_m == pytest.approx(2.0 * CONTACT_LOOKBACK_S, abs=0.05) and abs(c.other_d_change_m) < 1e-6
    assert c.closing_d_mps == pytest.approx(2.0, abs=0.05) and abs(c.closing_s_mps) < 0.2
    assert 0.0 < c.lateral_offset_m < vehicle.width_m and math.isclose(c.gap_m, 1.0, abs_tol=0.05)
