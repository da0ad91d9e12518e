"""What every car sees at one instant: ``Observation``, the type the simulator builds and the game's IRP
providers read. It lives below both (sim/ and game/ import it; it imports neither)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.planning.types import FrenetState, Predictions
from hybrid_planner_ros.prediction import OpponentPrediction, predictions_for_agent

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Observation:
    """All agents' states at ``time_s`` [s] (episode time), arrays (n_agents,).

    Frenet (race-line frame): s [m] in [0, lap), s_dot [m/s], s_ddot [m/s^2], d [m] (left +), d_dot [m/s],
    d_ddot [m/s^2]. Map: x, y [m], yaw [rad], v [m/s], a [m/s^2]. progress_m [m]: distance along s since the
    start (laps included). prediction: every agent's predicted motion (row i is agent i; None from Simulator.observation(predict=False)).
    opponents_prediction: the same as the opponents (every agent but ``ego_index``) predict it, where their
    model differs (SimConfig.opponents_prediction); None: they use ``prediction``.
    """

    time_s: float
    agent_ids: tuple[str, ...]
    s_m: FloatArray
    s_dot_mps: FloatArray
    s_ddot_mps2: FloatArray
    d_m: FloatArray
    d_dot_mps: FloatArray
    d_ddot_mps2: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray
    v_mps: FloatArray
    a_mps2: FloatArray
    progress_m: FloatArray
    prediction: OpponentPrediction | None
    opponents_prediction: OpponentPrediction | None = None
    ego_index: int = 0

    @property
    def n_agents(self) -> int:
        return int(self.s_m.size)

    def frenet_state(self, agent_index: int) -> FrenetState:
        """The planner's start state of agent ``agent_index`` (s_dot floored at 0)."""
        i = agent_index
        return FrenetState(
            float(self.s_m[i]),
            max(float(self.s_dot_mps[i]), 0.0),
            float(self.s_ddot_mps2[i]),
            float(self.d_m[i]),
            float(self.d_dot_mps[i]),
            float(self.d_ddot_mps2[i]),
        )

    def predictions_of_others(self, agent_index: int) -> Predictions:
        """The planner's Predictions of every other agent, as agent ``agent_index`` predicts them."""
        own = self.opponents_prediction is not None and agent_index != self.ego_index
        prediction = self.opponents_prediction if own else self.prediction
        if prediction is None:
            raise ValueError("this observation holds no predictions (Simulator.observation(predict=False))")
        return predictions_for_agent(prediction, agent_index)
