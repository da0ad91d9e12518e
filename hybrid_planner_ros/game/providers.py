"""IRP providers for the simulator's game hook (``SamplingPolicy(irp_provider=...)``, sim/policies.py).

A provider is called at every replan of its agent as ``provider(agent_index, time_s, observation)`` and
returns ``(IRP | None, p_vel)``. Two are here:

* ``FixedThetaIRP(ref, theta, config)``: a fixed strategy theta (data generation: each simulated agent
  drives its own theta from the Table I ranges). The IRP is ``build_irp`` of the agent against every other
  car in the observation; p_vel = theta.p_vel.
* ``GameIRP(model, ref, ascent_config, irp_config)``: theta* = argmax_theta Phi(x, theta) online with
  ``inference.solve``, warm-started from the agent's previous solution; p_vel = theta*.p_vel. It records the
  wall time of every solve (time.perf_counter) and the ascent iterations for runtime statistics; they never
  feed back into the result.

Agent states come from the observation: s [m], d [m], speed v [m/s] and the heading error
psi = wrap(yaw - heading_ref(s)) [rad]. Both providers pickle (run_episodes uses multiprocessing): a
reference that is the process cache's ``sim.cached_reference(name)`` travels as its name (the receiver uses
its own cached copy), any other as its arrays; a GameIRP built from a model *path* pickles only the path and
loads the model lazily in each process, one built from a GameModel pickles the model's tensors.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Sequence

import numpy as np

from hybrid_planner_ros.angles import wrap_angle
from hybrid_planner_ros.game.guidance import Guidance, GuidanceConfig, GuidanceEngine, load_guidance_config
from hybrid_planner_ros.game.inference import AscentConfig, load_ascent_config
from hybrid_planner_ros.game.irp import AgentState, IRPConfig, Theta, build_irp, load_irp_config
from hybrid_planner_ros.game.irp import warm_up as warm_up_irp
from hybrid_planner_ros.game.model import GameModel
from hybrid_planner_ros.observation import Observation
from hybrid_planner_ros.planning.types import IRP
from hybrid_planner_ros.track import Reference


def observation_agents(ref: Reference, observation: Observation) -> list[AgentState]:
    """Every agent of ``observation`` as an AgentState (s, d, v >= 0, heading error to the race line)."""
    psi = wrap_angle(observation.yaw_rad - ref.heading(observation.s_m))
    return [
        AgentState(float(observation.s_m[k]), float(observation.d_m[k]), max(float(observation.v_mps[k]), 0.0), float(psi[k]))
        for k in range(observation.n_agents)
    ]


class _CachedReference:
    """Pickled stand-in for a reference that is the process cache's ``cached_reference(name)``: only the
    name travels, the receiving process takes (or builds) its own cached copy."""

    def __init__(self, name: str) -> None:
        self.name = name

    def resolve(self) -> Reference:
        from hybrid_planner_ros.assets import cached_reference

        return cached_reference(self.name)


def _pack_reference(ref: Reference) -> Reference | _CachedReference:
    from hybrid_planner_ros.assets import cached_reference

    # The spec (a vendored name or a CSV path), not the name: a CSV track's name is only its file stem.
    try:
        if ref.spec and cached_reference.cache_info().currsize and cached_reference(ref.spec) is ref:
            return _CachedReference(ref.spec)
    except (FileNotFoundError, ValueError, KeyError):
        pass
    return ref  # a reference of its own travels whole (about 1 MB for Yas Marina)


def _unpack_state(state: dict) -> dict:
    if isinstance(state.get("ref"), _CachedReference):
        state["ref"] = state["ref"].resolve()
    return state


def _split(agents: Sequence[AgentState], agent_index: int) -> tuple[AgentState, list[AgentState]]:
    if not 0 <= agent_index < len(agents):
        raise ValueError(f"agent_index {agent_index} out of range for {len(agents)} agents")
    return agents[agent_index], [a for k, a in enumerate(agents) if k != agent_index]


class FixedThetaIRP:
    """IRP of one agent with a fixed theta against all other agents (module doc).

    ref: the race-line reference; theta: the agent's Theta (Table I ranges); config: IRPConfig.
    ``__call__(agent_index, time_s, observation) -> (IRP, theta.p_vel)``.
    """

    def __init__(self, ref: Reference, theta: Theta, config: IRPConfig | None = None) -> None:
        if not isinstance(theta, Theta):
            raise ValueError(f"theta must be a Theta, got {type(theta).__name__}")
        self.ref = ref
        self.theta = theta
        self.config = config if config is not None else load_irp_config()
        warm_up_irp()

    def __call__(self, agent_index: int, time_s: float, observation: Observation) -> tuple[IRP | None, float]:
        ego, others = _split(observation_agents(self.ref, observation), agent_index)
        return build_irp(self.ref, ego, others, self.theta, self.config).irp, self.theta.p_vel

    def __getstate__(self) -> dict:
        return {**self.__dict__, "ref": _pack_reference(self.ref)}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(_unpack_state(state))

    def __repr__(self) -> str:
        return f"FixedThetaIRP({self.ref.name}, {self.theta})"


class GameIRP:
    """The guidance engine (game/guidance.py) of every agent at its replans: theta* by ascent on the learned
    potential, warm-started per agent (module doc).

    model: a GameModel, or the path of a model file (loaded on first use in each process, not pickled);
    ref: the race-line reference; ascent_config: AscentConfig (its ``irp`` is replaced by ``irp_config``
    when that is given); guidance_config: the opponent selection (None: config/irp_inference.yaml);
    opponent_thetas: the assumed thetas of the two other seats (default: middle).

    State per agent index: a GuidanceEngine (its warm start; ``reset()`` clears it, and the engine clears it
    itself when an agent's time_s does not increase, i.e. a new episode started), and the lists
    ``solve_times_s`` [s] and ``iterations`` of every call (``stats()``).
    """

    def __init__(
        self,
        model: GameModel | str | Path,
        ref: Reference,
        ascent_config: AscentConfig | None = None,
        irp_config: IRPConfig | None = None,
        opponent_thetas: Sequence[Theta] | None = None,
        guidance_config: GuidanceConfig | None = None,
    ) -> None:
        if isinstance(model, (str, Path)):
            self._model_path: Path | None = Path(model)
            self._model: GameModel | None = None
        elif isinstance(model, GameModel):
            self._model_path, self._model = None, model
        else:
            raise ValueError(f"model must be a GameModel or a model file path, got {type(model).__name__}")
        config = ascent_config if ascent_config is not None else load_ascent_config()
        self.ascent_config = replace(config, irp=irp_config) if irp_config is not None else config
        self.guidance_config = guidance_config if guidance_config is not None else load_guidance_config()
        self.ref = ref
        self.opponent_thetas = tuple(opponent_thetas) if opponent_thetas is not None else None
        self._engines: dict[int, GuidanceEngine] = {}
        self._last: dict[int, Guidance] = {}
        self.solve_times_s: list[float] = []
        self.iterations: list[int] = []

    @property
    def model(self) -> GameModel:
        """The GameModel (loaded from the path on first use)."""
        if self._model is None:
            assert self._model_path is not None
            self._model = GameModel.load(self._model_path)
        return self._model

    def reset(self, agent_index: int | None = None) -> None:
        """Forget the warm start of ``agent_index`` (None: of every agent). Statistics are kept."""
        for k, engine in self._engines.items():
            if agent_index is None or k == agent_index:
                engine.reset()
                self._last.pop(k, None)

    def engine(self, agent_index: int) -> GuidanceEngine:
        if agent_index not in self._engines:
            self._engines[agent_index] = GuidanceEngine(self.model, self.ref, self.ascent_config, self.guidance_config, self.opponent_thetas)
        return self._engines[agent_index]

    def __call__(self, agent_index: int, time_s: float, observation: Observation) -> tuple[IRP | None, float | None]:
        ego, others = _split(observation_agents(self.ref, observation), agent_index)
        guidance = self.engine(agent_index).step(time_s, ego, others)
        self.solve_times_s.append(guidance.solve_time_s)
        self.iterations.append(guidance.iterations)
        self._last[agent_index] = guidance
        return guidance.irp.irp, guidance.p_vel

    def last_theta(self, agent_index: int) -> Theta | None:
        """The agent's latest theta* (None before its first call, after a reset or a race-line fallback)."""
        last = self._last.get(agent_index)
        return None if last is None else last.theta

    def stats(self) -> dict:
        """Runtime statistics of every call so far: calls, median / p95 / p99 / max solve time [ms],
        mean and max ascent iterations (empty dict before the first call)."""
        if not self.solve_times_s:
            return {}
        ms = 1e3 * np.asarray(self.solve_times_s)
        it = np.asarray(self.iterations)
        return {
            "calls": int(ms.size),
            "median_ms": float(np.median(ms)),
            "p95_ms": float(np.percentile(ms, 95)),
            "p99_ms": float(np.percentile(ms, 99)),
            "max_ms": float(ms.max()),
            "mean_iterations": float(it.mean()),
            "max_iterations": int(it.max()),
        }

    def __getstate__(self) -> dict:
        state = {**self.__dict__, "ref": _pack_reference(self.ref), "_engines": {}}
        if self._model_path is not None:
            state["_model"] = None  # reloaded lazily in the receiving process
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(_unpack_state(state))

    def __repr__(self) -> str:
        source = str(self._model_path) if self._model_path is not None else "in-memory model"
        return f"GameIRP({source}, {self.ref.name})"
