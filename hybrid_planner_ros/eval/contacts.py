"""Who hit whom: a pure classifier of the simulator's ego contacts (``sim.contacts.ContactEvent``) and the
per-configuration tallies of ``hybrid-eval contacts`` (docs/evaluation.md, "Contacts: who hit whom").

E is the ego, O the other car; gap g = wrap(s_O - s_E) (> 0: O ahead), offset e = d_O - d_E, L x W the cars'
rectangle, psi a car's yaw relative to the race line. Every threshold is a named constant below.

1. Contact axis: which face the cars crossed when the overlap began. In the race-line frame a car covers
   along s the half-length h_s = (L/2)|cos psi| + (W/2)|sin psi| and across it h_d = (L/2)|sin psi| + (W/2)|cos psi|.
   The penetrations are p_s = h_s,E + h_s,O - |g| and p_d = h_d,E + h_d,O - |e|, the closing speeds c_s, c_d
   (ContactEvent, over the step). If either p <= 0 (the boxes are apart on that axis), the axis of the smaller
   p; else the axis that the closing speed crossed in the shorter time, p / c (infinite where c <= 0: the cars
   were not approaching on that axis); if neither closed, the smaller p. The s axis is **in line** (a nose met
   a tail), the d axis **alongside** (side met side). (|g| < L is no test of "alongside": every contact of two
   cars in line has |g| < L.)
2. Lateral moves. Over the last ``CONTACT_LOOKBACK_S`` (0.5 s) each car's move towards the other:
   m_E = sign(e) * (d_E(t) - d_E(t - 0.5 s)) and m_O = -sign(e) * (d_O(t) - d_O(t - 0.5 s)) [m]; their sum
   m_E + m_O is how much the lateral gap closed.
3. Kind, the first rule that applies:
   a. in line, O ahead (g > 0): ``rear_end_by_ego`` (the ego ran into the car ahead);
   b. in line, O behind (g <= 0): ``rear_ended`` (the car behind ran into the ego);
   c. alongside, the lateral gap closed by at least ``LATERAL_MOVE_M`` and one car did at least
      ``MOVER_SHARE`` of it (m_X >= MOVER_SHARE (m_E + m_O)): ``lateral_move``, by that car (the mover);
   d. alongside otherwise: ``side`` (side by side, the gap closed little or both cars closed it).
4. Fault, a simple stewarding rule: the car behind is responsible for a rear-end contact (a: ego at
   fault; b: not); the car that moved into the other's line is responsible for a lateral move (c: the ego
   is at fault iff it is the mover); in a side contact the car that moved more towards the other over the
   lookback (m_E > m_O) is responsible, and on an exact tie the car behind (g > 0). A lateral move that
   ends with the cars in line (a late move across the nose of the car behind) is a rear-end under rule a/b.
   In tight hairpins (radius ~15 m, low speeds, large yaw to the race line) the Frenet boxes of rule 1 are
   coarse, and there a contact can be near the line between two kinds.
5. Lap zone, at the ego's s: ``corner`` if |kappa| of the race line reaches ``CORNER_KAPPA_1PM`` within
   +- ``CORNER_WINDOW_M`` (chicanes included); else ``braking`` if the race line's speed profile falls
   ahead, dv_ref/ds < -``BRAKING_DVDS_1PS`` somewhere in the next ``BRAKING_LOOKAHEAD_M``; else ``straight``.
   The same rules with the moves of rule 2 measured against the track (``track_frame_move``) give the
   track-frame columns of the report: where the race line sweeps across the track, a car that holds its
   place moves in the race-line frame and one that follows the race line does not.
6. Phase: ``start`` if the contact came within ``START_PHASE_S`` of the episode's start, else ``race``. The
   randomized set draws the start speeds and spacing independently, so some starts put a car behind another
   that it could not avoid by braking (docs/evaluation.md, "Start collisions"); those contacts come in the
   first seconds whatever either planner does.
7. IRP shifting: at the ego's last replan before the contact the planner weighed an IRP (w_strat > 0) whose
   largest |d_IRP| over the next 50 m (``RecordingIRP.shift_m``) was at least ``IRP_SHIFT_MIN_M``; None for
   an ego without guidance (the baseline).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from hybrid_planner_ros.sim.contacts import ContactEvent

KINDS = ("rear_end_by_ego", "rear_ended", "side", "lateral_move")
ZONES = ("braking", "corner", "straight")
PHASES = ("start", "race")
LATERAL_MOVE_M = 0.5  # rule c: the lateral gap closed by at least this over the lookback [m]
MOVER_SHARE = 2.0 / 3.0  # rule c: the mover did at least this share of the closing [-]
CORNER_KAPPA_1PM = 0.01  # rule 5: |kappa| of a corner (radius <= 100 m) [1/m]
CORNER_WINDOW_M = 15.0  # rule 5: the corner test looks this far either side of the ego [m]
BRAKING_DVDS_1PS = 0.05  # rule 5: v_ref falling faster than this along s [1/s] (2.5 m/s^2 at 50 m/s)
BRAKING_LOOKAHEAD_M = 100.0  # rule 5: the braking test looks this far ahead of the ego [m]
IRP_SHIFT_MIN_M = 0.25  # rule 7: an IRP off the race line by at least this within 50 m [m]
START_PHASE_S = 3.0  # rule 6: a contact this soon after the start is a start contact [s]
ZONE_STEP_M = 1.0  # sampling of the race line for the zone tests [m]
THRESHOLDS = {
    "LATERAL_MOVE_M": LATERAL_MOVE_M,
    "MOVER_SHARE": round(MOVER_SHARE, 4),
    "CORNER_KAPPA_1PM": CORNER_KAPPA_1PM,
    "CORNER_WINDOW_M": CORNER_WINDOW_M,
    "BRAKING_DVDS_1PS": BRAKING_DVDS_1PS,
    "BRAKING_LOOKAHEAD_M": BRAKING_LOOKAHEAD_M,
    "IRP_SHIFT_MIN_M": IRP_SHIFT_MIN_M,
    "START_PHASE_S": START_PHASE_S,
}


@dataclass(frozen=True)
class ContactClass:
    """The classification of one contact (module doc): kind in KINDS; mover 'ego' | 'other' for a lateral
    move, else None; at_fault: the ego is responsible; zone in ZONES; irp_shifting (None: no guidance);
    axis 'in_line' | 'alongside' with the penetrations p_s, p_d [m] and the moves m_E, m_O [m]; phase in PHASES."""

    kind: str
    at_fault: bool
    mover: str | None
    zone: str
    irp_shifting: bool | None
    axis: str
    p_s_m: float
    p_d_m: float
    ego_move_m: float
    other_move_m: float
    phase: str


def _half_extents(yaw_rel_rad: float, length_m: float, width_m: float) -> tuple[float, float]:
    c, s = abs(np.cos(yaw_rel_rad)), abs(np.sin(yaw_rel_rad))
    return 0.5 * length_m * c + 0.5 * width_m * s, 0.5 * length_m * s + 0.5 * width_m * c


def _in_line(p_s: float, p_d: float, closing_s: float, closing_d: float) -> bool:
    """Rule 1: True if the cars met across the s axis (nose to tail), False if across the d axis."""
    if p_s <= 0.0 or p_d <= 0.0:
        return p_s <= p_d
    t_s = p_s / closing_s if closing_s > 0.0 else np.inf
    t_d = p_d / closing_d if closing_d > 0.0 else np.inf
    if np.isinf(t_s) and np.isinf(t_d):
        return p_s <= p_d
    return bool(t_s <= t_d)


def lap_zone(ref, s_m: float) -> str:
    """'corner', 'braking' or 'straight' at arc length ``s_m`` of the reference (rule 5)."""
    around = np.mod(s_m + np.arange(-CORNER_WINDOW_M, CORNER_WINDOW_M + 0.5 * ZONE_STEP_M, ZONE_STEP_M), ref.length_m)
    if np.max(np.abs(ref.interp(ref.kappa_1pm, around))) >= CORNER_KAPPA_1PM:
        return "corner"
    ahead = s_m + np.arange(0.0, BRAKING_LOOKAHEAD_M + 0.5 * ZONE_STEP_M, ZONE_STEP_M)
    v = ref.interp(ref.v_ref_mps, np.mod(ahead, ref.length_m))
    if np.min(np.diff(v) / ZONE_STEP_M) < -BRAKING_DVDS_1PS:
        return "braking"
    return "straight"


def track_frame_move(ref, d_change_m: float, s_m: float, v_mps: float, lookback_s: float) -> float:
    """A car's lateral move over the lookback measured against the track instead of the race line:
    d_change minus the shift of the centre line relative to the race line, c = (w_l - w_r) / 2, over the
    stretch the car covered (about v * lookback). Where the race line sweeps across the track (Monza's
    first chicane: from the left edge to 1.55 m off the right one in 32 m) a car holding its place on the
    track moves in the race-line frame, and a car following the race line does not."""
    centre = ref.centre_offset(np.mod(np.array([s_m - v_mps * lookback_s, s_m]), ref.length_m))
    return float(d_change_m - (centre[1] - centre[0]))


def classify_contact(
    contact: ContactEvent,
    ref,
    length_m: float,
    width_m: float,
    irp_shift_m: float | None = None,
    w_strat: float | None = None,
    frame: str = "raceline",
) -> ContactClass:
    """Classify one contact (module doc, rules 1-6). ref: the race-line Reference (zone); length_m, width_m:
    the cars' rectangle [m]; irp_shift_m, w_strat: the ego's guidance at its last replan (None: no guidance);
    frame: 'raceline' (the moves of rule 2 as recorded) or 'track' (``track_frame_move``: against the track)."""
    if frame not in ("raceline", "track"):
        raise ValueError(f"frame must be 'raceline' or 'track', got {frame!r}")
    if not (length_m > 0.0 and width_m > 0.0):
        raise ValueError(f"length_m and width_m must be > 0, got {length_m}, {width_m}")
    (hs_e, hd_e), (hs_o, hd_o) = (_half_extents(y, length_m, width_m) for y in (contact.ego_yaw_rel_rad, contact.other_yaw_rel_rad))
    p_s = hs_e + hs_o - abs(contact.gap_m)
    p_d = hd_e + hd_o - abs(contact.lateral_offset_m)
    side_sign = float(np.sign(contact.lateral_offset_m))
    ego_change, other_change = contact.ego_d_change_m, contact.other_d_change_m
    if frame == "track":
        ego_change = track_frame_move(ref, ego_change, contact.ego_s_m, contact.ego_v_mps, contact.lookback_s)
        other_change = track_frame_move(ref, other_change, contact.other_s_m, contact.other_v_mps, contact.lookback_s)
    m_e = side_sign * ego_change
    m_o = -side_sign * other_change
    ego_behind = contact.gap_m > 0.0
    mover = None
    if _in_line(p_s, p_d, contact.closing_s_mps, contact.closing_d_mps):
        axis = "in_line"
        kind = "rear_end_by_ego" if ego_behind else "rear_ended"
        at_fault = ego_behind
    else:
        axis = "alongside"
        closed = m_e + m_o
        if closed >= LATERAL_MOVE_M and m_e >= MOVER_SHARE * closed:
            kind, mover, at_fault = "lateral_move", "ego", True
        elif closed >= LATERAL_MOVE_M and m_o >= MOVER_SHARE * closed:
            kind, mover, at_fault = "lateral_move", "other", False
        else:
            kind = "side"
            at_fault = m_e > m_o or (m_e == m_o and ego_behind)
    shifting = None
    if irp_shift_m is not None:
        shifting = bool(irp_shift_m >= IRP_SHIFT_MIN_M and (w_strat is None or w_strat > 0.0))
    phase = "start" if contact.t_s < START_PHASE_S else "race"
    zone = lap_zone(ref, contact.ego_s_m)
    return ContactClass(kind, bool(at_fault), mover, zone, shifting, axis, float(p_s), float(p_d), float(m_e), float(m_o), phase)


def guidance_at(t_s: float, call_t_s: Sequence[float], values: Sequence[float], dt_s: float) -> float | None:
    """The value of the ego's last replan before the step that ended at ``t_s`` (call time <= t_s - dt_s);
    None when there was none."""
    k = int(np.searchsorted(np.asarray(call_t_s, dtype=float), t_s - dt_s + 1e-9, side="right")) - 1
    return float(values[k]) if 0 <= k < len(values) else None


# -- tallies over a configuration's cached episodes --------------------------------------------------------


def classified_contacts(document: Mapping, ref, length_m: float, width_m: float) -> list[dict]:
    """Every contact of a cached configuration (``run_config``'s document) with its classification: dicts
    with the episode index, the contact's fields, ``irp_shift_m``, ``w_strat`` and the ContactClass fields.
    Raises ValueError for an entry recorded without contacts (a cache from before CACHE_VERSION 2)."""
    rows = []
    for entry in document["episodes"]:
        if "contacts" not in entry:
            raise ValueError(f"episode {entry.get('index')} has no contact record: rerun the configuration (CACHE_VERSION >= 2)")
        for c in entry["contacts"]:
            event = ContactEvent.from_dict(c)
            cls = classify_contact(event, ref, length_m, width_m, c.get("irp_shift_m"), c.get("w_strat"))
            track = classify_contact(event, ref, length_m, width_m, frame="track")
            rows.append(
                {
                    "episode": int(entry["index"]),
                    **c,
                    **cls.__dict__,
                    "track_kind": track.kind,
                    "track_mover": track.mover,
                    "track_at_fault": track.at_fault,
                }
            )
    return rows


def start_collisions(rows: Sequence[Mapping]) -> set[int]:
    """The episodes whose first ego contact is a start contact (rule 6), of classified contacts."""
    first: dict[int, Mapping] = {}
    for r in rows:
        if r["episode"] not in first or r["t_s"] < first[r["episode"]]["t_s"]:
            first[r["episode"]] = r
    return {e for e, r in first.items() if r["phase"] == "start"}


def tally(rows: Sequence[Mapping], episodes: Sequence[Mapping]) -> dict:
    """Counts of classified contacts: total, at fault / not, by kind (with the lateral moves split by mover),
    by zone, by phase, with the IRP shifting (0 for an ego without guidance), and the episodes with an at-fault contact / with
    contacts none at fault / whose first contact is a start contact."""
    by_kind = {k: {"at_fault": 0, "not_at_fault": 0} for k in KINDS}
    by_zone = {z: {"at_fault": 0, "not_at_fault": 0} for z in ZONES}
    by_phase = {p: {"at_fault": 0, "not_at_fault": 0} for p in PHASES}
    shifting = {"at_fault": 0, "not_at_fault": 0}
    movers = {"ego": 0, "other": 0}
    for r in rows:
        f = "at_fault" if r["at_fault"] else "not_at_fault"
        by_kind[r["kind"]][f] += 1
        by_zone[r["zone"]][f] += 1
        by_phase[r["phase"]][f] += 1
        if r["irp_shifting"]:
            shifting[f] += 1
        if r["mover"] is not None:
            movers[r["mover"]] += 1
    fault_eps = {r["episode"] for r in rows if r["at_fault"]}
    contact_eps = {r["episode"] for r in rows}
    track_rows = [r for r in rows if "track_at_fault" in r]
    track_movers = {"ego": sum(r["track_mover"] == "ego" for r in track_rows), "other": sum(r["track_mover"] == "other" for r in track_rows)}
    return {
        "episodes": len(episodes),
        "contacts": len(rows),
        "at_fault": sum(bool(r["at_fault"]) for r in rows),
        "not_at_fault": sum(not r["at_fault"] for r in rows),
        "episodes_with_contact": len(contact_eps),
        "episodes_at_fault": len(fault_eps),
        "episodes_not_at_fault_only": len(contact_eps - fault_eps),
        "episodes_start": len(start_collisions(rows)),
        "by_kind": by_kind,
        "lateral_move_by": movers,
        "by_zone": by_zone,
        "by_phase": by_phase,
        "irp_shifting": shifting,
        "track_frame": {
            "at_fault": sum(bool(r["track_at_fault"]) for r in track_rows),
            "episodes_at_fault": len({r["episode"] for r in track_rows if r["track_at_fault"]}),
            "lateral_move_by": track_movers,
        },
    }


def study_contacts(documents: Mapping[str, Mapping], ref, length_m: float, width_m: float) -> dict[str, tuple[list[dict], dict]]:
    """{configuration: (classified contacts, tally)} of cached configuration documents, in their order."""
    out = {}
    for name, document in documents.items():
        rows = classified_contacts(document, ref, length_m, width_m)
        out[name] = (rows, tally(rows, document["episodes"]))
    return out
