"""How many episodes of the randomized set start in a pair of cars that braking alone cannot keep apart,
and how often those episodes end in an ego collision (docs/evaluation.md, "Why the baseline collides").

A pair (car behind, car ahead within 200 m) is "tight" at the start when the car behind cannot come down to
the speed of the car ahead within the gap at a braking deceleration of BRAKE_MPS2 while the car ahead holds
its speed: (v_behind - v_ahead)^2 / (2 BRAKE_MPS2) + car length > gap. An episode is tight when a pair with
the ego in it is. (Until 2026-12-24 the test was (v_behind^2 - v_ahead^2) / (2 BRAKE_MPS2) + car length > gap,
which leaves out the car ahead's own travel and flagged far too many starts: docs/evaluation.md, "Start collisions,
measured again".) Reads the cached 1000-episode study of a configuration (run `hybrid-eval study --episodes 1000`
first); runs no episode.

    .venv/bin/python scripts/start_feasibility.py [--track YasMarina] [--config w0] [--episodes 1000]
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from hybrid_planner_ros.eval.studies import StudyOptions, scenario_set
from hybrid_planner_ros.sim import cached_reference, cached_vehicle
from hybrid_planner_ros.laps import wrap_gap

BRAKE_MPS2 = 15.0  # REFERENCE section 4: braking about 15-20 m/s^2
LOOK_AHEAD_M = 200.0
EARLY_S = 3.0


def tight_start(states, length_m: float, car_length_m: float) -> bool:
    s = np.array([a.s_m for a in states])
    v = np.array([a.s_dot_mps for a in states])
    for behind in range(len(states)):
        for ahead in range(len(states)):
            if behind == ahead or 0 not in (behind, ahead):
                continue
            gap = wrap_gap(s[ahead] - s[behind], length_m)
            if 0.0 < gap < LOOK_AHEAD_M and max(v[behind] - v[ahead], 0.0) ** 2 / (2.0 * BRAKE_MPS2) + car_length_m > gap:
                return True
    return False


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--track", default="YasMarina")
    parser.add_argument("--config", default="w0", help="cached configuration (w0: the baseline; schedule: the default)")
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--cache", default="runs/eval")
    args = parser.parse_args()
    ref, vehicle = cached_reference(args.track), cached_vehicle()
    path = Path(args.cache) / f"{ref.name}-random-n{args.episodes}-d0" / f"{args.config}.json"
    if not path.is_file():
        print(f"start_feasibility: error: no cached run at {path}", file=sys.stderr)
        return 2
    episodes = json.loads(path.read_text())["episodes"]
    scenarios = scenario_set(ref, vehicle, "random", StudyOptions("game", 10.0, episodes=args.episodes))
    tight = np.array([tight_start(sc.initial_states, ref.length_m, vehicle.length_m) for sc in scenarios])
    collided = np.array([e["metrics"]["ego_collided"] for e in episodes])
    early = np.array([bool(e["contacts"]) and e["contacts"][0]["t_s"] < EARLY_S for e in episodes])
    out = {
        "track": ref.name,
        "config": args.config,
        "episodes": len(episodes),
        "brake_mps2": BRAKE_MPS2,
        "tight_starts": int(tight.sum()),
        "collided_tight": int(collided[tight].sum()),
        "collided_other": int(collided[~tight].sum()),
        "first_contact_before_3s_tight": int(early[tight].sum()),
        "first_contact_before_3s_other": int(early[~tight].sum()),
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
