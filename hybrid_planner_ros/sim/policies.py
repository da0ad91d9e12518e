"""What drives an agent (``Policy``) and the standard sampling-planner policy; what it sees, ``Observation``,
is hybrid_planner_ros/observation.py (re-exported here).

Every agent has its own policy. At each replanning instant the simulator builds one Observation of all
agents (their Frenet and map states and a prediction of every car) and calls each due agent's policy with
its index; the policy returns a ``PlanResult`` or a ``Trajectory``. Game-theoretic guidance plugs in through
an ``IRPProvider`` that returns the IRP and p_vel for the agent (None, 1.0: the baseline planner).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from hybrid_planner_ros.planning.schedule import WStratSchedule
from hybrid_planner_ros.observation import Observation
from hybrid_planner_ros.planning.types import IRP, FrenetState, PlanResult, Predictions
from hybrid_planner_ros.sim.trajectory import Trajectory
from hybrid_planner_ros.track import Reference

__all__ = ["ConstantSpeedPolicy", "IRPProvider", "Observation", "Planner", "Policy", "SamplingPolicy"]


class Planner(Protocol):
    """What SamplingPolicy needs of a planner: its reference and one planning cycle (a SamplingPlanner, or a
    wrapper of one such as the evaluation's TimedPlanner)."""

    @property
    def reference(self) -> Reference: ...

    def plan(
        self, state: FrenetState, predictions: Predictions | None = None, irp: IRP | None = None, p_vel: float = 1.0, w_strat: float | None = None
    ) -> PlanResult: ...


@runtime_checkable
class Policy(Protocol):
    """Plans for one agent: (agent index, observation of all agents) -> its new trajectory.

    A policy may also define ``reset(agent_index, rng)`` (called once per episode with the episode's
    numpy Generator, e.g. to draw random parameters); the simulator calls it when present.
    """

    def __call__(self, agent_index: int, observation: Observation) -> PlanResult | Trajectory: ...


@runtime_checkable
class IRPProvider(Protocol):
    """Game-theoretic guidance hook: (agent index, time [s], observation) -> (IRP or None, p_vel or None:
    the policy's own p_vel, e.g. for a race-line IRP that carries no speed strategy)."""

    def __call__(self, agent_index: int, time_s: float, observation: Observation) -> tuple[IRP | None, float | None]: ...


@dataclass(frozen=True)
class SamplingPolicy:
    """The sampling planner as a policy: the observation's predictions of the others (SimConfig.prediction),
    the IRP and p_vel from ``irp_provider`` when given (else no IRP and ``p_vel``), weight ``w_strat``
    (0: the baseline planner), scaled per call by ``schedule`` when it is given and enabled."""

    planner: Planner
    w_strat: float = 0.0
    p_vel: float = 1.0
    irp_provider: IRPProvider | None = None
    schedule: WStratSchedule | None = None

    def __post_init__(self) -> None:
        if not (np.isfinite(self.w_strat) and self.w_strat >= 0.0):
            raise ValueError(f"w_strat must be a finite number >= 0, got {self.w_strat}")
        if not (np.isfinite(self.p_vel) and self.p_vel > 0.0):
            raise ValueError(f"p_vel must be a finite number > 0, got {self.p_vel}")

    def __call__(self, agent_index: int, observation: Observation) -> PlanResult:
        state = observation.frenet_state(agent_index)
        predictions = observation.predictions_of_others(agent_index)
        irp, p_vel = (None, None) if self.irp_provider is None else self.irp_provider(agent_index, observation.time_s, observation)
        w = self.w_strat
        p_vel = float(self.p_vel if p_vel is None else p_vel)
        if self.schedule is not None and w > 0.0:
            others = np.arange(observation.n_agents) != agent_index
            s_dot = np.maximum(observation.s_dot_mps, 0.0)  # as every published state carries it (cars do not reverse)
            situation = (observation.s_m[agent_index], s_dot[agent_index], observation.s_m[others], s_dot[others], self.planner.reference.length_m)
            w = self.schedule.weight(w, *situation)
            p_vel = self.schedule.speed_scale(p_vel, *situation)
        return self.planner.plan(state, predictions, irp=irp, p_vel=p_vel, w_strat=w)


@dataclass(frozen=True)
class ConstantSpeedPolicy:
    """A car that holds its Frenet speed and lateral offset: s(t) = s0 + s_dot0 t, d(t) = d0, sampled at
    t = 0, dt, ..., T (dt = horizon_s / n_steps); yaw = psi_ref(s) (the offset curve runs parallel to the
    race line), v = s_dot (1 - kappa d), a = 0. For tests and as a scripted opponent."""

    reference: Reference
    horizon_s: float = 3.0
    n_steps: int = 30

    def __post_init__(self) -> None:
        if not (self.horizon_s > 0.0 and isinstance(self.n_steps, int) and self.n_steps >= 1):
            raise ValueError(f"horizon_s must be > 0 and n_steps an integer >= 1, got {self.horizon_s}, {self.n_steps}")

    def __call__(self, agent_index: int, observation: Observation) -> Trajectory:
        ref = self.reference
        t = np.linspace(0.0, self.horizon_s, self.n_steps + 1)
        s_dot = max(float(observation.s_dot_mps[agent_index]), 0.0)
        s = float(observation.s_m[agent_index]) + s_dot * t
        d = np.full_like(t, float(observation.d_m[agent_index]))
        x, y = ref.to_cartesian(s, d)
        zeros = np.zeros_like(t)
        return Trajectory(
            t_s=t,
            x_m=x,
            y_m=y,
            yaw_rad=np.unwrap(ref.heading(s)),
            v_mps=s_dot * (1.0 - ref.interp(ref.kappa_1pm, s) * d),
            a_mps2=zeros,
            s_m=s,
            s_dot_mps=np.full_like(t, s_dot),
            s_ddot_mps2=zeros,
            d_m=d,
            d_dot_mps=zeros,
            d_ddot_mps2=zeros,
        )
