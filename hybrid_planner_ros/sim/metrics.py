"""Episode metrics and their summary over a set of episodes (the paper's collisions and average dP).

Race order: with s_i0 the start positions and p_i the progress [m] (distance along s, laps included),
the total position of agent i is P_i = wrap(s_i0 - s_ego,0) + p_i, wrap into [-L/2, L/2); its rank is
the number of agents with a larger P (0 = leading). The ego's net position change is
    dP = rank_start - rank_end   (+1 per overtake, -1 per being overtaken).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def ranks(total_position_m: FloatArray) -> NDArray[np.int64]:
    """Rank of every agent (0 = furthest ahead); ties share the better rank."""
    p = np.asarray(total_position_m, dtype=np.float64)
    return np.sum(p[None, :] > p[:, None], axis=1).astype(np.int64)


@dataclass(frozen=True)
class EpisodeMetrics:
    """What one episode scored. Per-agent tuples are indexed like the scenario's agents.

    ego_collision_events: contacts (rising edges of rectangle overlap) between the ego and any car;
    ego_collided: at least one. collision_events: per agent, with any car. delta_position: the ego's dP.
    start_rank / end_rank: the ego's (0 = leading). progress_m [m] per agent. min_centre_distance_m /
    min_clearance_m: smallest centre distance / rectangle clearance (0 in contact) between the ego and any
    opponent over the episode (inf with no opponent). max_penetration_m: deepest ego overlap [m].
    offtrack_events: per agent, times its centre left the bounds. planner_fallbacks: per agent, plans with
    no feasible candidate. duration_s: simulated time [s]; steps: integration steps.
    """

    ego_index: int
    ego_collision_events: int
    ego_collided: bool
    collision_events: tuple[int, ...]
    delta_position: int
    start_rank: int
    end_rank: int
    progress_m: tuple[float, ...]
    min_centre_distance_m: float
    min_clearance_m: float
    max_penetration_m: float
    offtrack_events: tuple[int, ...]
    planner_fallbacks: tuple[int, ...]
    duration_s: float
    steps: int

    @property
    def ego_offtrack_events(self) -> int:
        return self.offtrack_events[self.ego_index]


def summarize(metrics: list[EpisodeMetrics]) -> dict:
    """The set's figures: episodes, episodes with an ego collision (the paper's 'collisions'), ego collision
    events, mean dP, mean dP by the ego's start rank, ego off-track events, smallest ego clearance [m]."""
    if not metrics:
        return {"episodes": 0}
    dp = np.array([m.delta_position for m in metrics], dtype=np.float64)
    by_rank = {}
    for rank in sorted({m.start_rank for m in metrics}):
        sel = [m.delta_position for m in metrics if m.start_rank == rank]
        by_rank[str(rank + 1)] = {"episodes": len(sel), "mean_dP": round(float(np.mean(sel)), 4)}
    return {
        "episodes": len(metrics),
        "collisions": int(sum(m.ego_collided for m in metrics)),
        "ego_collision_events": int(sum(m.ego_collision_events for m in metrics)),
        "mean_dP": round(float(dp.mean()), 4),
        "dP_by_start_position": by_rank,
        "ego_offtrack_events": int(sum(m.ego_offtrack_events for m in metrics)),
        "min_ego_clearance_m": round(float(min(m.min_clearance_m for m in metrics)), 3),
        "planner_fallbacks": int(sum(sum(m.planner_fallbacks) for m in metrics)),
    }
