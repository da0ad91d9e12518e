"""Who hit whom (hybrid_planner_ros/eval/contacts.py): hand-made contacts for every kind, the precedence of
the rules, the fault rule, the lap zones on a synthetic race line, the IRP-shifting flag, the join with the
ego's guidance, the tallies, and the report's table and figure."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hybrid_planner_ros.eval.contacts import (
    BRAKING_LOOKAHEAD_M,
    CORNER_WINDOW_M,
    IRP_SHIFT_MIN_M,
    LATERAL_MOVE_M,
    MOVER_SHARE,
    START_PHASE_S,
    classified_contacts,
    classify_contact,
    guidance_at,
    lap_zone,
    start_collisions,
    study_contacts,
    tally,
)
from hybrid_planner_ros.eval.recording import irp_shift_m
from hybrid_planner_ros.planning.types import IRP
from hybrid_planner_ros.sim.contacts import ContactEvent
from hybrid_planner_ros.track import Reference

L, W = 5.2, 1.9


@pytest.fixture(scope="module")
def ref():
    """A 2000 m lap sampled every 1 m: straight at 80 m/s, braking 800-1000 m (80 -> 30 m/s), a corner of
    radius 50 m at 1000-1100 m at 30 m/s, accelerating again 1100-1300 m, straight to the end."""
    n = 2000
    s = np.arange(n, dtype=float)
    kappa = np.where((s >= 1000) & (s < 1100), 0.02, 0.0)
    v = np.interp(s, [0, 800, 1000, 1100, 1300, 2000], [80, 80, 30, 30, 80, 80])
    theta = 2 * np.pi * s / n
    return Reference(
        "synthetic", s, 318.3 * np.cos(theta), 318.3 * np.sin(theta), theta + np.pi / 2, kappa, np.full(n, 6.0), np.full(n, 6.0), v, float(n)
    )


def contact(**values) -> ContactEvent:
    """Two cars in line on a straight, the other 5 m ahead, nobody moving sideways; override any field."""
    base = dict(
        t_s=5.0,
        other_index=1,
        ego_s_m=400.0,
        ego_d_m=0.0,
        ego_v_mps=40.0,
        ego_yaw_rel_rad=0.0,
        ego_d_change_m=0.0,
        other_s_m=405.0,
        other_d_m=0.0,
        other_v_mps=35.0,
        other_yaw_rel_rad=0.0,
        other_d_change_m=0.0,
        ego_x_m=0.0,
        ego_y_m=0.0,
        gap_m=5.0,
        lateral_offset_m=0.0,
        closing_s_mps=5.0,
        closing_d_mps=0.0,
        overlap_m=0.2,
        lookback_s=0.5,
    )
    base.update(values)
    return ContactEvent(**base)


def classify(c: ContactEvent, ref, **kw):
    return classify_contact(c, ref, L, W, **kw)


# -- kinds and fault --------------------------------------------------------------------------------------


def test_the_ego_running_into_the_car_ahead_is_a_rear_end_by_the_ego_and_its_fault(ref):
    r = classify(contact(gap_m=5.0, lateral_offset_m=0.3), ref)
    assert (r.kind, r.at_fault, r.axis, r.mover) == ("rear_end_by_ego", True, "in_line", None)
    assert r.p_s_m == pytest.approx(0.2) and r.p_d_m == pytest.approx(1.6)


def test_the_car_behind_running_into_the_ego_is_rear_ended_and_not_its_fault(ref):
    r = classify(contact(gap_m=-5.0, lateral_offset_m=-0.3, closing_s_mps=4.0), ref)
    assert (r.kind, r.at_fault, r.axis) == ("rear_ended", False, "in_line")


def test_a_lateral_move_that_ends_in_line_is_still_a_rear_end(ref):
    # the car ahead cut across 1 m towards the ego, but the cars met nose to tail: the car behind's contact
    r = classify(contact(gap_m=5.0, lateral_offset_m=0.5, other_d_change_m=-1.0), ref)
    assert (r.kind, r.at_fault) == ("rear_end_by_ego", True)
    assert r.other_move_m == pytest.approx(1.0)


def test_the_ego_moving_into_a_car_alongside_is_a_lateral_move_by_the_ego_and_its_fault(ref):
    # other 1 m ahead, 1.8 m to the left, the gap across closing at 1 m/s: side to side; the ego moved 0.8 m left
    r = classify(contact(gap_m=1.0, lateral_offset_m=1.8, closing_d_mps=1.0, ego_d_change_m=0.8), ref)
    assert (r.kind, r.mover, r.at_fault, r.axis) == ("lateral_move", "ego", True, "alongside")
    assert r.ego_move_m == pytest.approx(0.8) and r.other_move_m == 0.0


def test_the_other_moving_into_the_ego_is_a_lateral_move_by_the_other_even_from_behind(ref):
    # other 2 m behind, 1.8 m to the right, moved 0.7 m left (towards the ego): its move, not the ego's fault
    r = classify(contact(gap_m=-2.0, lateral_offset_m=-1.8, closing_s_mps=-1.0, closing_d_mps=1.4, other_d_change_m=0.7), ref)
    assert (r.kind, r.mover, r.at_fault) == ("lateral_move", "other", False)
    assert r.other_move_m == pytest.approx(0.7)


def test_a_lateral_move_needs_the_gap_to_close_and_one_car_to_do_most_of_it(ref):
    alongside = dict(gap_m=1.0, lateral_offset_m=1.8, closing_d_mps=1.0)
    # both moved towards each other, 0.8 m and 0.5 m: the ego did 62 % < MOVER_SHARE -> side, the ego's (it moved more)
    r = classify(contact(**alongside, ego_d_change_m=0.8, other_d_change_m=-0.5), ref)
    assert 0.8 / 1.3 < MOVER_SHARE and (r.kind, r.at_fault) == ("side", True)
    # 1.0 m and 0.4 m: 71 % -> the ego's lateral move
    r = classify(contact(**alongside, ego_d_change_m=1.0, other_d_change_m=-0.4), ref)
    assert (r.kind, r.mover, r.at_fault) == ("lateral_move", "ego", True)
    # both moved 2 m the same way (the ego following the other across): the gap closed 0.2 m only -> side
    r = classify(contact(**alongside, ego_d_change_m=2.2, other_d_change_m=2.0), ref)
    assert r.ego_move_m + r.other_move_m == pytest.approx(0.2) and (r.kind, r.at_fault) == ("side", True)
    # the ego alone, but less than LATERAL_MOVE_M
    r = classify(contact(**alongside, ego_d_change_m=LATERAL_MOVE_M - 0.1), ref)
    assert r.kind == "side" and r.at_fault


def test_side_contact_fault_goes_to_the_car_that_moved_more_towards_the_other_and_on_a_tie_to_the_car_behind(ref):
    alongside = dict(lateral_offset_m=1.85, gap_m=1.0, closing_d_mps=0.5)
    r = classify(contact(**alongside, ego_d_change_m=0.1, other_d_change_m=-0.3), ref)
    assert (r.kind, r.at_fault) == ("side", False)
    r = classify(contact(**alongside, ego_d_change_m=0.3, other_d_change_m=-0.1), ref)
    assert (r.kind, r.at_fault) == ("side", True)
    # exact tie, nobody moved: the car behind is responsible
    assert classify(contact(**alongside), ref).at_fault is True
    assert classify(contact(**{**alongside, "gap_m": -1.0}), ref).at_fault is False


def test_the_contact_axis_is_the_face_the_closing_speed_crossed(ref):
    # 4 m behind the ego and 1.7 m to its left: boxes overlap 1.2 m along s and 0.2 m across. The car behind
    # closes at 4 m/s along s and drifts away sideways: its nose met the ego's tail (not the smaller overlap)
    c = contact(gap_m=-4.0, lateral_offset_m=1.7, closing_s_mps=4.0, closing_d_mps=-0.5)
    r = classify(c, ref)
    assert (r.p_s_m, r.p_d_m) == (pytest.approx(1.2), pytest.approx(0.2))
    assert (r.axis, r.kind, r.at_fault) == ("in_line", "rear_ended", False)
    # closing across at 1 m/s: 0.2 m took 0.2 s, 1.2 m along s 0.3 s -> they met side to side
    assert classify(replace(c, closing_d_mps=1.0), ref).axis == "alongside"
    # neither closing (the contact came from a yaw change): the smaller overlap
    assert classify(replace(c, closing_s_mps=0.0, closing_d_mps=0.0), ref).axis == "alongside"
    # boxes apart along s (a yawed corner reaches across): the s axis whatever the closing
    assert classify(replace(c, gap_m=-5.5, closing_d_mps=3.0), ref).axis == "in_line"


def test_the_contact_axis_uses_the_cars_yaw(ref):
    # other 4.5 m ahead, 1.5 m to the left, closing at 1 m/s both ways, having moved 0.9 m towards the ego.
    # Two straight cars overlap p_s = 5.2 - 4.5 = 0.7 (0.7 s at 1 m/s) and p_d = 1.9 - 1.5 = 0.4 (0.4 s): they
    # met side to side (the other's move). With the other yawed 30 deg it reaches 2.73 m along s and 2.12 m
    # across: p_s = 0.83 s < p_d = 1.57 s, so its yawed tail met the ego's nose: a rear-end.
    c = contact(gap_m=4.5, lateral_offset_m=1.5, closing_s_mps=1.0, closing_d_mps=1.0, other_d_change_m=-0.9)
    r = classify(c, ref)
    assert r.axis == "alongside" and (r.kind, r.mover, r.at_fault) == ("lateral_move", "other", False)
    yawed = classify(replace(c, other_yaw_rel_rad=np.radians(30.0)), ref)
    assert yawed.axis == "in_line" and (yawed.kind, yawed.at_fault) == ("rear_end_by_ego", True)
    assert yawed.p_s_m == pytest.approx(2.6 + 2.6 * np.cos(np.radians(30)) + 0.95 * 0.5 - 4.5)


def test_bad_car_size_is_rejected(ref):
    with pytest.raises(ValueError):
        classify_contact(contact(), ref, 0.0, W)


# -- zones and the IRP ---------------------------------------------------------------------------------------


def test_lap_zones_on_the_synthetic_lap(ref):
    assert lap_zone(ref, 400.0) == "straight"
    assert lap_zone(ref, 800.0 - BRAKING_LOOKAHEAD_M - 5.0) == "straight"  # braking starts beyond the look-ahead
    assert lap_zone(ref, 800.0 - BRAKING_LOOKAHEAD_M + 5.0) == "braking"
    assert lap_zone(ref, 900.0) == "braking"
    assert lap_zone(ref, 1000.0 - CORNER_WINDOW_M + 2.0) == "corner"  # the corner is within the window
    assert lap_zone(ref, 1050.0) == "corner"
    assert lap_zone(ref, 1200.0) == "straight"  # accelerating out of it
    assert lap_zone(ref, 1950.0) == "straight"  # across the finish line
    assert classify(contact(ego_s_m=1050.0), ref).zone == "corner"


def test_irp_shifting_needs_a_shifted_irp_and_a_weight(ref):
    assert classify(contact(), ref).irp_shifting is None  # no guidance (the baseline)
    assert classify(contact(), ref, irp_shift_m=IRP_SHIFT_MIN_M + 0.1, w_strat=10.0).irp_shifting is True
    assert classify(contact(), ref, irp_shift_m=IRP_SHIFT_MIN_M + 0.1, w_strat=0.0).irp_shifting is False  # schedule off
    assert classify(contact(), ref, irp_shift_m=IRP_SHIFT_MIN_M - 0.1, w_strat=10.0).irp_shifting is False


def test_irp_shift_is_the_largest_offset_within_the_window_ahead_across_the_finish_line():
    s = np.arange(1990.0, 2060.0, 5.0)  # unwrapped past a 2000 m lap
    d = np.where(s < 2040.0, 0.0, 2.0)
    d[2] = -0.7  # 2000 m, 10 m ahead
    irp = IRP(s, d)
    assert irp_shift_m(irp, 1990.0, 50.0, 2000.0) == pytest.approx(2.0)  # 2040 m is 50 m ahead
    assert irp_shift_m(irp, 1990.0, 45.0, 2000.0) == pytest.approx(0.7)
    assert irp_shift_m(IRP(s - 2000.0, d), 1990.0, 45.0, 2000.0) == pytest.approx(0.7)  # the same IRP on the next lap's s
    assert irp_shift_m(irp, 500.0, 50.0, 2000.0) == 0.0  # nothing of the IRP ahead


def test_guidance_at_takes_the_last_replan_before_the_step():
    calls = [0.0, 0.1, 0.2, 0.3]
    values = [1.0, 2.0, 3.0, 4.0]
    assert guidance_at(0.05, calls, values, 0.05) == 1.0  # the step 0 -> 0.05 ran on the plan of t = 0
    assert guidance_at(0.2, calls, values, 0.05) == 2.0  # 0.15 -> 0.2: the plan of 0.1
    assert guidance_at(0.25, calls, values, 0.05) == 3.0
    assert guidance_at(9.0, calls, values, 0.05) == 4.0
    assert guidance_at(0.01, calls, values, 0.05) is None


# -- tallies and the report ------------------------------------------------------------------------------------


def _document(ref, per_episode):
    return {
        "episodes": [
            {"index": k, "contacts": [{**c.as_dict(), "irp_shift_m": shift, "w_strat": 10.0} for c, shift in cs]} for k, cs in enumerate(per_episode)
        ]
    }


def test_tally_counts_kinds_fault_zones_and_episodes(ref):
    doc = _document(
        ref,
        [
            [(contact(), 0.5), (contact(gap_m=-5.0, ego_s_m=1050.0), 0.0)],  # rear-end by the ego + rear-ended in the corner
            [(contact(gap_m=-2.0, lateral_offset_m=-1.8, closing_d_mps=1.0, other_d_change_m=0.7, ego_s_m=900.0), 0.4)],  # by the other, braking
            [],
            [(contact(gap_m=1.0, lateral_offset_m=1.8, closing_d_mps=1.0, ego_d_change_m=0.8), 0.0)],  # lateral move by the ego
        ],
    )
    rows = classified_contacts(doc, ref, L, W)
    assert [r["kind"] for r in rows] == ["rear_end_by_ego", "rear_ended", "lateral_move", "lateral_move"]
    t = tally(rows, doc["episodes"])
    assert (t["episodes"], t["contacts"], t["at_fault"], t["not_at_fault"]) == (4, 4, 2, 2)
    assert (t["episodes_with_contact"], t["episodes_at_fault"], t["episodes_not_at_fault_only"]) == (3, 2, 1)
    assert t["by_kind"]["rear_end_by_ego"] == {"at_fault": 1, "not_at_fault": 0}
    assert t["by_kind"]["lateral_move"] == {"at_fault": 1, "not_at_fault": 1} and t["lateral_move_by"] == {"ego": 1, "other": 1}
    assert t["by_zone"] == {
        "braking": {"at_fault": 0, "not_at_fault": 1},
        "corner": {"at_fault": 0, "not_at_fault": 1},
        "straight": {"at_fault": 2, "not_at_fault": 0},
    }
    assert t["irp_shifting"] == {"at_fault": 1, "not_at_fault": 1}
    assert t["by_phase"] == {"start": {"at_fault": 0, "not_at_fault": 0}, "race": {"at_fault": 2, "not_at_fault": 2}} and t["episodes_start"] == 0
    assert study_contacts({"a": doc}, ref, L, W)["a"][1] == t


def test_phase_and_the_collisions_decided_at_the_start(ref):
    doc = _document(
        ref,
        [
            [(contact(t_s=START_PHASE_S + 4.0), 0.0), (contact(t_s=1.0, gap_m=-5.0), 0.0)],  # first contact (listed second) at 1 s
            [(contact(t_s=START_PHASE_S), 0.0)],  # at the boundary: a race contact
            [(contact(t_s=START_PHASE_S - 0.05), 0.0)],
        ],
    )
    rows = classified_contacts(doc, ref, L, W)
    assert [r["phase"] for r in rows] == ["race", "start", "race", "start"]
    assert start_collisions(rows) == {0, 2}
    t = tally(rows, doc["episodes"])
    assert t["episodes_start"] == 2
    assert t["by_phase"] == {"start": {"at_fault": 1, "not_at_fault": 1}, "race": {"at_fault": 2, "not_at_fault": 0}}


def test_an_entry_without_a_contact_record_is_refused(ref):
    with pytest.raises(ValueError, match="CACHE_VERSION"):
        classified_contacts({"episodes": [{"index": 0, "metrics": {}}]}, ref, L, W)


def test_report_table_and_figure(ref, tmp_path):
    from hybrid_planner_ros.eval import plots, report
    from hybrid_planner_ros.eval.contacts import THRESHOLDS

    doc = _document(ref, [[(contact(ego_x_m=300.0, ego_y_m=50.0), 0.5)], [(contact(gap_m=-5.0, ego_s_m=1050.0, ego_x_m=-100.0), None)]])
    study = study_contacts({"w0": doc, "schedule": doc}, ref, L, W)
    text = report.contacts_markdown(
        {n: t for n, (_, t) in study.items()}, {"w0": "baseline"}, ["schedule"], "hybrid-eval contacts", 0, "test", THRESHOLDS
    )
    assert "| baseline | 2 | 2 | 1 | 1 | 2 | 1 | 1 |" in text
    assert "| baseline | 1 / 0 | 0 / 1 | 0 / 0 | 0 | 0 |" in text
    assert "| schedule | 1 / 0 | 0 / 1 |" in text and text.count("| baseline |") == 5  # no IRP row for the baseline
    assert "| baseline | 1 | 1 | 0 | 0 |" in text  # the track-frame table: on this synthetic lap both frames agree
    assert "| baseline | 0 / 0 | 1 / 1 | 0 | 2 |" in text  # the phase table: both contacts at 5 s
    png = plots.plot_contacts(tmp_path / "contacts.png", "test", ref, [("baseline", study["w0"][0]), ("schedule", [])])
    assert png.is_file() and png.stat().st_size > 10_000


def test_cache_entries_join_each_contact_with_the_egos_guidance_of_its_last_replan():
    from types import SimpleNamespace

    from hybrid_planner_ros.eval.runner import _contacts

    provider = SimpleNamespace(call_t_s=[0.0, 0.1, 0.2], shift_m=[0.0, 1.23456, 0.4])
    timed = SimpleNamespace(w_strat=[0.0, 7.5, 10.0])
    events = [contact(t_s=0.2), contact(t_s=0.25)]
    entries = _contacts(events, provider, timed, 0.05)
    assert [(e["irp_shift_m"], e["w_strat"]) for e in entries] == [(1.2346, 7.5), (0.4, 10.0)]
    assert ContactEvent.from_dict(entries[0]) == contact(t_s=0.2)
    assert [(e["irp_shift_m"], e["w_strat"]) for e in _contacts(events, None, timed, 0.05)] == [(None, 0.0), (None, 0.0)]


def test_in_the_track_frame_the_car_following_a_sweeping_race_line_is_the_mover():
    """The race line sweeps from 3 m left of the centre to 3 m right of it over 400-440 m (Monza's first
    chicane in miniature: c = (w_l - w_r) / 2 rises 0.15 m per metre). A slow car on the right holding its
    place on the track moves left against the race line; the ego on the race line moves right against the
    track. The race-line frame blames the slow car, the track frame the ego."""
    n = 2000
    s = np.arange(n, dtype=float)
    w_left = np.interp(s, [0, 400, 440, 2000], [2.0, 2.0, 8.0, 8.0])
    theta = 2 * np.pi * s / n
    sweep = Reference(
        "sweep", s, 318.3 * np.cos(theta), 318.3 * np.sin(theta), theta + np.pi / 2, np.zeros(n), w_left, 10.0 - w_left, np.full(n, 30.0), float(n)
    )
    c = contact(
        ego_s_m=420.0,
        ego_v_mps=11.0,
        other_s_m=420.5,
        other_v_mps=4.0,
        gap_m=0.5,
        ego_d_m=0.0,
        other_d_m=-2.6,
        lateral_offset_m=-2.6,
        closing_s_mps=-7.0,
        closing_d_mps=1.2,
        other_d_change_m=0.6,
        ego_d_change_m=0.0,
    )
    raceline = classify(c, sweep)
    assert (raceline.kind, raceline.mover, raceline.at_fault) == ("lateral_move", "other", False)
    track = classify(c, sweep, frame="track")
    assert (track.kind, track.mover, track.at_fault) == ("lateral_move", "ego", True)
    assert track.ego_move_m == pytest.approx(0.15 * 11.0 * 0.5) and track.other_move_m == pytest.approx(0.6 - 0.15 * 4.0 * 0.5)
    # Where the race line runs parallel to the track the two frames agree.
    straight = replace(c, ego_s_m=1000.0, other_s_m=1000.5)
    assert classify(straight, sweep, frame="track") == classify(straight, sweep)
    with pytest.raises(ValueError, match="frame"):
        classify(c, sweep, frame="centre")


def test_a_long_title_is_wrapped_to_the_figure_width():
    """A study's title holds its command; one line of it ran off both edges of the contact figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hybrid_planner_ros.eval.plots import wrapped_title

    fig = plt.figure(figsize=(13.0, 8.0))
    command = "Ego contacts on Spielberg (hybrid-eval study --track Spielberg --episodes 300 " + "--model models/multi_track/game_model.pt " * 4 + ")"
    lines = wrapped_title(command, fig, 9).split("\n")
    plt.close(fig)
    assert len(lines) > 1 and max(len(line) for line in lines) <= 13.0 * 72.0 / (0.55 * 9)
    assert " ".join(lines) == command and wrapped_title("short", plt.figure(), 9) == "short"
