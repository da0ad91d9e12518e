"""Where two screening runs part: the episodes in which run A's hybrid ego gains more places than run B's,
run again with both runs' settings and a log, and the first moment B's ego is 3 m behind A's.

    .venv/bin/python scripts/trace_divergence.py TRACK SET RUN_A RUN_B [N]

Reads runs/trials/TRACK-RUN-setSET.json (scripts/safety_trials.py's output, its overrides included), takes
the first N (16) episodes where A's schedule row has the higher dP, runs them for both and prints, per
episode, where and at what speeds B's ego fell behind, with the other cars' gaps, offsets and speeds and
both runs' guidance over the 2 s before (p_vel, the scheduled w_strat, the IRP's shift), and the means of
p_vel, w_strat and the ego's progress. A diagnostic: nothing is decided on it.
"""

import json
import sys
from multiprocessing import get_context
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from safety_trials import STUDY_EPISODES, screening_setup  # noqa: E402

from hybrid_planner_ros.eval.runner import run_episode_job, warm_caches  # noqa: E402

BEHIND_M = 3.0


def run(track: str, set_seed: int, name: str, episodes: list[int]) -> dict[int, dict]:
    saved = json.loads((Path("runs/trials") / f"{track}-{name}-set{set_seed}.json").read_text())
    specs, scenarios, seeds, context = screening_setup(
        track, STUDY_EPISODES, name, {**saved["overrides"], "set": set_seed}, ["schedule"], record_log=True
    )
    warm_caches(context, specs)
    with get_context("fork").Pool(2) as pool:
        entries = pool.map(run_episode_job, [(i, scenarios[i], seeds[i], specs[0], context) for i in episodes])
    return {e["index"]: e for e in entries}


def guidance_before(log: dict, t_s: float, window_s: float = 2.0) -> str:
    g = log["ego_guidance"]
    t = np.asarray(g["t_s"])
    pick = (t > t_s - window_s) & (t <= t_s)
    return (
        f"{np.mean(np.asarray(g['p_vel'])[pick]):.3f} / {np.mean(np.asarray(g['w_strat'])[pick]):.2f} / "
        f"{np.mean(np.abs(np.asarray(g['irp_shift_m'])[pick])):.2f}"
    )


def main() -> None:
    if len(sys.argv) < 5:
        sys.exit(__doc__)
    track, set_seed, name_a, name_b = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
    n = int(sys.argv[5]) if len(sys.argv) > 5 else 16
    dp = {
        name: json.loads((Path("runs/trials") / f"{track}-{name}-set{set_seed}.json").read_text())["results"]["schedule"]["dp"]
        for name in (name_a, name_b)
    }
    episodes = [i for i, (a, b) in enumerate(zip(dp[name_a], dp[name_b])) if a > b][:n]
    a, b = run(track, set_seed, name_a, episodes), run(track, set_seed, name_b, episodes)
    for i in episodes:
        la, lb = a[i]["log"], b[i]["log"]
        behind = np.asarray(la["progress_m"])[:, 0] - np.asarray(lb["progress_m"])[:, 0]
        if not (behind > BEHIND_M).any():
            print(f"episode {i}: {name_b}'s ego is never {BEHIND_M:.0f} m behind")
            continue
        k = int(np.argmax(behind > BEHIND_M))
        progress, s, d, v = (np.asarray(lb[key]) for key in ("progress_m", "s_m", "d_m", "v_mps"))
        print(
            f"episode {i}: dP {a[i]['metrics']['delta_position']:+d} -> {b[i]['metrics']['delta_position']:+d}; "
            f"{BEHIND_M:.0f} m behind at t = {la['t_s'][k]:.1f} s, s = {s[k, 0]:.0f} m: ego v {np.asarray(la['v_mps'])[k, 0]:.1f} -> "
            f"{v[k, 0]:.1f} m/s, d {np.asarray(la['d_m'])[k, 0]:+.1f} -> {d[k, 0]:+.1f} m; others (in {name_b}) gap "
            f"{np.round(progress[k, 1:] - progress[k, 0], 1)} m, d {np.round(d[k, 1:], 1)} m, v {np.round(v[k, 1:], 1)} m/s"
        )
        t_k = la["t_s"][k]
        print(
            "    the 2 s before, mean p_vel / w_strat / |IRP shift| [m]: "
            + "; ".join(f"{name} {guidance_before(log, t_k)}" for name, log in ((name_a, la), (name_b, lb)))
        )
    for name, entries in ((name_a, a), (name_b, b)):
        es = list(entries.values())
        print(
            f"{name}: mean dP {np.mean([e['metrics']['delta_position'] for e in es]):+.3f}, p_vel {np.mean([e['mean_p_vel'] for e in es]):.3f}, "
            f"w_strat {np.mean([e['mean_w_strat'] for e in es]):.2f}, ego progress {np.mean([e['metrics']['progress_m'][0] for e in es]):.0f} m"
        )


if __name__ == "__main__":
    main()
