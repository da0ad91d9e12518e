"""What one car planned, and whom it planned against: one episode of a screening set run again, printing each
plan of agent AGENT (0 = the ego) from T0 (0) up to time T [s]: its state, the feasible count, whether it fell back, the
chosen plan's speed at 1 s and at the horizon and its end offset, and for every other car the gap along s
now, as predicted at 1.5 s and at 3 s, against the plan's own progress (the prediction it planned against).

    .venv/bin/python scripts/trace_agent_plans.py TRACK SET EPISODE AGENT T [from=T0] [row=schedule] [GROUP.KEY=VALUE ...]

SET and EPISODE index the 1000-episode set as scripts/safety_trials.py draws it (set=SET); the overrides are
safety_trials.py's (pred., opp., plan., ego., sched., irp., sim.). A diagnostic: nothing is decided on it.
It found that a car ahead brakes hard on a straight when it predicts the car behind to drive through it
(docs/evaluation.md, "A car ahead that makes room").
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from safety_trials import parse, screening_setup  # noqa: E402

from hybrid_planner_ros.eval.runner import run_episode_job, warm_caches  # noqa: E402
from hybrid_planner_ros.laps import wrap_gap  # noqa: E402
from hybrid_planner_ros.sim import policies  # noqa: E402
from hybrid_planner_ros.sim.runner import cached_reference  # noqa: E402


def traced(call, agent: int, from_s: float, until_s: float, length_m: float):
    """``SamplingPolicy.__call__`` that also prints agent ``agent``'s plans from ``from_s`` up to ``until_s``."""

    def wrapper(policy, agent_index, observation):
        result = call(policy, agent_index, observation)
        if agent_index == agent and from_s - 1e-9 <= observation.time_s <= until_s + 1e-9:
            state = observation.frenet_state(agent_index)
            print(
                f"t {observation.time_s:5.2f}  s {state.s_m:7.1f}  v {state.s_dot_mps:5.1f}  a {state.s_ddot_mps2:6.1f}  d {state.d_m:5.2f}"
                f" | feasible {result.counts.feasible}/{result.counts.total}  fallback {result.fallback}"
                f"  v@1s {result.s_dot_mps[np.searchsorted(result.t_s, 1.0 - 1e-9)]:5.1f}  v@T {result.s_dot_mps[-1]:5.1f}  d@T {result.d_m[-1]:5.2f}"
            )
            others = observation.predictions_of_others(agent_index)
            own_15, own_3 = (wrap_gap(result.s_m[k] - state.s_m, length_m) for k in (int(np.searchsorted(result.t_s, 1.5 - 1e-9)), -1))
            columns = (int(np.searchsorted(others.t_s[0], 1.5 - 1e-9)), -1)  # t_s is (n_opp, n_pred), one clock
            other_index = [k for k in range(observation.n_agents) if k != agent_index]  # the rows of ``others``
            for row in range(others.n_opponents):
                now = wrap_gap(observation.s_m[other_index[row]] - state.s_m, length_m)
                at_15, at_3 = (wrap_gap(others.s_m[row, k] - state.s_m, length_m) for k in columns)
                print(
                    f"      other {row}: gap {now:+6.1f} m, predicted {at_15:+6.1f} at 1.5 s and {at_3:+6.1f} at 3 s"
                    f" (own plan {own_15:+6.1f}, {own_3:+6.1f}); d {others.d_m[row, 0]:5.2f} -> {others.d_m[row, -1]:5.2f}"
                )
        return result

    return wrapper


def main() -> None:
    if len(sys.argv) < 6:
        sys.exit(__doc__)
    track, set_seed, episode, agent, until_s = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5])
    rest = [a for a in sys.argv[6:] if not a.startswith(("row=", "from="))]
    row = next((a[4:] for a in sys.argv[6:] if a.startswith("row=")), "schedule")
    from_s = float(next((a[5:] for a in sys.argv[6:] if a.startswith("from=")), 0.0))
    over, _ = parse(rest)
    over["set"] = set_seed
    specs, scenarios, seeds, context = screening_setup(track, episode + 1, "trace", over, [row])
    warm_caches(context, specs)
    print(scenarios[episode])
    length_m = cached_reference(track).length_m
    policies.SamplingPolicy.__call__ = traced(policies.SamplingPolicy.__call__, agent, from_s, until_s, length_m)
    entry = run_episode_job((episode, scenarios[episode], seeds[episode], specs[0], context))
    print("contacts:", [(round(c["t_s"], 2), c["other_index"], round(c["ego_s_m"], 1)) for c in entry["contacts"]])


if __name__ == "__main__":
    main()
