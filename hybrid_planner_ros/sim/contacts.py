"""The record of every new ego contact: what both cars were doing when their rectangles began to overlap.

One ``ContactEvent`` per rising edge of overlap between the ego and another car, exactly the events that
``EpisodeMetrics.ego_collision_events`` counts, taken at the end of the step in which the overlap began.
It is observation only: building it reads the simulator's state and changes nothing.

Quantities (race-line Frenet frame, gap and offset from the ego to the other car):
    gap_m = wrap(s_other - s_ego)                   > 0: the other car is ahead
    lateral_offset_m = d_other - d_ego              > 0: the other car is to the ego's left
    closing_s_mps = -sign(gap) (gap - gap_prev) / dt         > 0: the gap along s shrank over the step
    closing_d_mps = -sign(offset) (offset - offset_prev) / dt  > 0: the lateral offset shrank over the step
    yaw_rel_rad = wrap(yaw - psi_ref(s))            heading relative to the race line
    d_change_m = d(t) - d(t - lookback_s)           each car's lateral move over the last CONTACT_LOOKBACK_S
                                                     (shorter, as given in lookback_s, early in an episode)
overlap_m is the separating-axis penetration depth at that step (sim.geometry).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

CONTACT_LOOKBACK_S = 0.5  # window of ContactEvent.*_d_change_m [s]: part of the record's definition, not a setting


@dataclass(frozen=True)
class ContactEvent:
    """One new contact of the ego with agent ``other_index`` at time ``t_s`` [s] (module doc for the signs).

    Per car (prefix ego_ / other_): s [m], d [m], v [m/s], yaw relative to the race line [rad], lateral move
    over the lookback [m]; ego_x_m, ego_y_m: the ego's centre on the map [m].
    """

    t_s: float
    other_index: int
    ego_s_m: float
    ego_d_m: float
    ego_v_mps: float
    ego_yaw_rel_rad: float
    ego_d_change_m: float
    other_s_m: float
    other_d_m: float
    other_v_mps: float
    other_yaw_rel_rad: float
    other_d_change_m: float
    ego_x_m: float
    ego_y_m: float
    gap_m: float
    lateral_offset_m: float
    closing_s_mps: float
    closing_d_mps: float
    overlap_m: float
    lookback_s: float

    def as_dict(self, digits: int = 4) -> dict:
        """The fields as a JSON-able dict, floats rounded to ``digits``."""
        return {k: (round(float(v), digits) if isinstance(v, float) else v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, values: dict) -> "ContactEvent":
        """The event of ``as_dict`` (other keys are ignored)."""
        names = cls.__dataclass_fields__
        # Any: each field's own type (other_index int, the rest float), which one dict type cannot say.
        typed: dict[str, Any] = {k: (int(v) if k == "other_index" else float(v)) for k, v in values.items() if k in names}
        return cls(**typed)
