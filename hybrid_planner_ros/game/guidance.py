"""The guidance engine: one car's (state, opponents, time) -> theta*, the IRP and p_vel, the same on the graph and in the simulator.

``GuidanceEngine.step`` is what the irp_inference node calls on every tick and what the simulator's
``GameIRP`` provider calls at every replan, so a graph race and a core episode are guided by one piece of
code. It decides, in this order:

1. opponent selection: opponents whose data are older than ``stale_after_s`` (relative to the car's own
   state) are dropped; of the rest, those within ``opponent_range_m`` along the track (wrapped gap; 0 =
   every opponent, what the evaluation measured) take part;
2. race-line fallback: with no model or no opponent left, the IRP is the race line (d = 0) and no speed
   strategy is given (p_vel None: the planner keeps its own);
3. otherwise theta* by ascent on the learned potential (game/inference.py), warm-started from the previous
   solution; the warm start is forgotten after a fallback step and when time does not increase (a new
   episode).

``refresh`` rebuilds the IRP for the newest states with the last theta*, without an ascent: the node
publishes the IRP at 20 Hz but solves at the planner's replanning instants in a simulated race, so that
its warm starts, and so its theta*, are the simulator's (docs/simulator.md, "Graph and core").

Times are arguments (sim or node time [s]); the engine reads the wall clock only to report its solve time.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

from hybrid_planner_ros.game import compiled
from hybrid_planner_ros.game.inference import AscentConfig, check_model, load_ascent_config, solve
from hybrid_planner_ros.game.irp import AgentState, IRPPath, Theta, build_irp
from hybrid_planner_ros.game.irp import warm_up as warm_up_irp
from hybrid_planner_ros.game.potential import PotentialWeights
from hybrid_planner_ros.laps import wrap_gap
from hybrid_planner_ros.settings import check_fields, load_section, setting
from hybrid_planner_ros.track import Reference

if TYPE_CHECKING:
    from hybrid_planner_ros.game.model import GameModel

GUIDANCE_NODE = "irp_inference"


@dataclass(frozen=True)
class GuidanceConfig:
    """Opponent selection of the guidance engine (module doc); values in config/irp_inference.yaml (``guidance``)."""

    opponent_range_m: float = setting("opponents farther than this along the track are ignored; 0 = every opponent", "m", 0.0, 10000.0)
    stale_after_s: float = setting("opponent data older than the car's own state by more than this are ignored", "s", 0.0, 60.0)

    def __post_init__(self) -> None:
        check_fields(self, "guidance")


def load_guidance_config(path=None) -> GuidanceConfig:
    return load_section(GuidanceConfig, GUIDANCE_NODE, "guidance", path)


@dataclass(frozen=True)
class Guidance:
    """One step's result: the IRP (with map poses), theta* (None: race-line fallback), Phi(theta*) [m],
    ascent iterations, the opponents used, and the wall time of the step [s]."""

    irp: IRPPath
    theta: Theta | None
    phi: float
    iterations: int
    n_opponents: int
    solve_time_s: float

    @property
    def raceline_only(self) -> bool:
        return self.theta is None

    @property
    def p_vel(self) -> float | None:
        """theta*.p_vel, or None after a fallback (the planner keeps its own speed scale)."""
        return None if self.theta is None else self.theta.p_vel


class GuidanceEngine:
    """theta*, IRP and p_vel for one car (module doc).

    model: a GameModel or its PotentialWeights (game/potential.py: the node's, read without torch), or None for
    the race-line IRP only; ref: the race-line reference; ascent: the
    ascent and IRP settings; config: the opponent selection; opponent_thetas: the assumed thetas of the
    two other seats (default: the middle of the ranges).
    """

    def __init__(
        self,
        model: "GameModel | PotentialWeights | None",
        ref: Reference,
        ascent: AscentConfig | None = None,
        config: GuidanceConfig | None = None,
        opponent_thetas: Sequence[Theta] | None = None,
    ) -> None:
        check_model(model, allow_none=True)
        self.model = model
        self.ref = ref
        self.ascent = ascent if ascent is not None else load_ascent_config()
        self.config = config if config is not None else load_guidance_config()
        self.opponent_thetas = tuple(opponent_thetas) if opponent_thetas is not None else None
        if model is not None and self.ascent.backend == "compiled":
            compiled.warm_up()  # compile or load the kernels now, not in the first solve
        warm_up_irp()
        self._previous: Theta | np.ndarray | None = None
        self._last_time_s: float | None = None
        self._last: Guidance | None = None

    def reset(self) -> None:
        """Forget the warm start."""
        self._previous, self._last_time_s, self._last = None, None, None

    def select_opponents(self, ego: AgentState, opponents: Sequence[AgentState], time_s: float, opponents_time_s: float | None) -> list[AgentState]:
        """The opponents that take part (module doc, step 1)."""
        if opponents_time_s is not None and time_s - opponents_time_s > self.config.stale_after_s:
            return []
        if self.config.opponent_range_m <= 0.0:
            return list(opponents)
        return [o for o in opponents if abs(float(wrap_gap(o.s_m - ego.s_m, self.ref.length_m))) <= self.config.opponent_range_m]

    def step(self, time_s: float, ego: AgentState, opponents: Sequence[AgentState], opponents_time_s: float | None = None) -> Guidance:
        """Guidance for the car in state ``ego`` at ``time_s`` [s] among ``opponents`` observed at
        ``opponents_time_s`` (None: now)."""
        if self._last_time_s is not None and time_s <= self._last_time_s:
            self.reset()  # a new episode, or time went back (a replayed bag): no warm start from another race
        self._last_time_s = float(time_s)
        start = time.perf_counter()
        selected = self.select_opponents(ego, opponents, time_s, opponents_time_s)
        if self.model is None or not selected:
            self._previous = None
            path = build_irp(self.ref, ego, [], Theta.middle(), self.ascent.irp)
            self._last = Guidance(path, None, float("nan"), 0, len(selected), time.perf_counter() - start)
            return self._last
        result = solve(self.model, self.ref, ego, selected, self._previous, self.ascent, self.opponent_thetas)
        self._previous = result.thetas if self.ascent.joint else result.theta
        self._last = Guidance(result.irp, result.theta, float(result.phi), int(result.iterations), len(selected), time.perf_counter() - start)
        return self._last

    def refresh(self, time_s: float, ego: AgentState, opponents: Sequence[AgentState], opponents_time_s: float | None = None) -> Guidance:
        """The IRP for the newest states with the last theta* (no ascent; the warm start is left as it is):
        what a tick between two solves publishes. Without a theta* yet, or after a fallback, a full ``step``."""
        last = self._last
        if last is None or last.theta is None or self._last_time_s is None or time_s < self._last_time_s:
            return self.step(time_s, ego, opponents, opponents_time_s)
        start = time.perf_counter()
        selected = self.select_opponents(ego, opponents, time_s, opponents_time_s)
        if self.model is None or not selected:
            return self.step(time_s, ego, opponents, opponents_time_s)
        path = build_irp(self.ref, ego, selected, last.theta, self.ascent.irp)
        return Guidance(path, last.theta, last.phi, 0, len(selected), time.perf_counter() - start)
