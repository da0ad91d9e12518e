"""The race picture (hybrid-bag plot and each hybrid-race run's race.png), read from a recorded bag: the
driven paths on the map with the race line, the track edges and the IRP; the race in the race line's
Frenet frame; the ego's gap to its nearest car; every car's speed."""

from __future__ import annotations

import textwrap
from collections import defaultdict
from pathlib import Path

import numpy as np

from hybrid_planner_ros.bag.reading import BagError, decode, read_messages


def _stamp_s(msg) -> float:
    """A message's header stamp [s]: the time it is about (sim time in a race), whatever clock stamped the bag."""
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def _state_row(timestamp_ns: int, msg) -> tuple:
    """(stamp [s], receive time [s], x, y [m], v [m/s], s, d [m]) of a VehicleState; s and d NaN unless it
    carries its exact Frenet state."""
    exact = bool(msg.frenet_valid)
    return (
        _stamp_s(msg),
        timestamp_ns * 1e-9,
        msg.pose.position.x,
        msg.pose.position.y,
        msg.v,
        msg.s if exact else np.nan,
        msg.d if exact else np.nan,
    )


def race_paths(path: str | Path) -> dict:
    """Per agent id (from VehicleState topics and VehicleStateArray) rows (t, x, y, v, s, d), time-sorted;
    the IRP samples, the planned trajectories (t, agent id, s, d) and the Track."""
    paths: dict[str, list] = defaultdict(list)
    irps, plans, track = [], [], None
    for topic, msgtype, timestamp, raw in read_messages(path):
        if msgtype == "hybrid_planner_msgs/msg/VehicleState":
            msg = decode(raw, msgtype)
            paths[msg.id].append(_state_row(timestamp, msg))
        elif msgtype == "hybrid_planner_msgs/msg/VehicleStateArray" and topic.endswith("opponents"):
            for state in decode(raw, msgtype).states:
                paths[state.id].append(_state_row(timestamp, state))
        elif msgtype == "nav_msgs/msg/Path" and topic.endswith("irp"):
            msg = decode(raw, msgtype)
            irps.append((_stamp_s(msg), [(p.pose.position.x, p.pose.position.y) for p in msg.poses]))
        elif msgtype == "hybrid_planner_msgs/msg/Track" and track is None:
            track = decode(raw, msgtype)
        elif msgtype == "hybrid_planner_msgs/msg/Trajectory":
            msg = decode(raw, msgtype)
            plans.append((_stamp_s(msg), msg.agent_id, np.array([p.s for p in msg.points]), np.array([p.d for p in msg.points])))
    unique = {}
    for agent, samples in paths.items():
        rows = np.array(samples)
        # A state's own stamp orders it (under lockstep one can be received after the clock moved on); the
        # receive time only for states published without stamps.
        times = rows[:, 0] if np.any(rows[:, 0] > 0.0) else rows[:, 1]
        rows = np.column_stack([times, rows[:, 2:]])
        _, first = np.unique(rows[:, 0], return_index=True)
        unique[agent] = rows[first]
    return {"paths": unique, "irps": irps, "plans": plans, "track": track}


def plot_race(path: str | Path, out_png: str | Path, title: str | None = None, time_marks_s: float = 2.0) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = race_paths(path)
    if not data["paths"]:
        raise BagError(f"{path}: no vehicle states to plot")
    fig = plt.figure(figsize=(17, 9))
    grid = fig.add_gridspec(3, 2, width_ratios=(1.0, 1.35), hspace=0.38, wspace=0.18)
    ax = fig.add_subplot(grid[:, 0])
    track = data["track"]
    all_xy = np.vstack([p[:, 1:3] for p in data["paths"].values()])
    if track is not None:
        x, y, yaw = np.asarray(track.x), np.asarray(track.y), np.asarray(track.yaw)
        nx, ny = -np.sin(yaw), np.cos(yaw)
        wl, wr = np.asarray(track.w_left), np.asarray(track.w_right)
        ax.plot(x, y, "--", color="0.6", lw=1, label="race line")
        ax.plot(x + wl * nx, y + wl * ny, color="0.3", lw=1)
        ax.plot(x - wr * nx, y - wr * ny, color="0.3", lw=1)
    for t_s, poses in data["irps"][:: max(1, len(data["irps"]) // 10)]:
        if poses:
            xy = np.array(poses)
            ax.plot(xy[:, 0], xy[:, 1], color="tab:green", alpha=0.35, lw=2)
    if data["irps"]:
        ax.plot([], [], color="tab:green", alpha=0.5, lw=2, label="IRP (every ~10th)")
    for agent, samples in sorted(data["paths"].items()):
        (line,) = ax.plot(samples[:, 1], samples[:, 2], lw=2, label=agent)
        t0 = samples[0, 0]
        marks = np.searchsorted(samples[:, 0], np.arange(t0, samples[-1, 0] + 1e-9, time_marks_s))
        marks = marks[marks < len(samples)]
        ax.scatter(samples[marks, 1], samples[marks, 2], color=line.get_color(), s=18, zorder=3)
        for k in marks:
            ax.annotate(
                f"{samples[k, 0] - t0:.0f}",
                (samples[k, 1], samples[k, 2]),
                fontsize=7,
                color=line.get_color(),
                xytext=(3, 3),
                textcoords="offset points",
            )
    pad = 30.0
    ax.set_xlim(all_xy[:, 0].min() - pad, all_xy[:, 0].max() + pad)
    ax.set_ylim(all_xy[:, 1].min() - pad, all_xy[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    # Wrapped to the map's width: a long title (the race's guidance) ran over the panels' titles beside it.
    ax.set_title(textwrap.fill(title or f"{Path(path).name} (marks every {time_marks_s:g} s)", 70), fontsize=10)
    ax.legend(loc="best", fontsize=8)
    _race_panels(fig, grid, data)
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return out_png


def nearest_gap(t_s: np.ndarray, s_m: np.ndarray, others: list[tuple[np.ndarray, np.ndarray]], lap_m: float) -> np.ndarray:
    """At each time t_s of a car at s_m, the signed gap along the track to the nearest of ``others``
    ((times, s) each, interpolated to t_s); > 0: that car is ahead."""
    from hybrid_planner_ros.laps import wrap_gap

    own = np.unwrap(s_m, period=lap_m)
    gaps = np.stack([wrap_gap(np.interp(t_s, times, np.unwrap(s, period=lap_m)) - own, lap_m) for times, s in others])
    return np.take_along_axis(gaps, np.argmin(np.abs(gaps), axis=0)[None], axis=0)[0]


def _distance_run(s_m: np.ndarray, start_m: float, lap_m: float) -> np.ndarray:
    """Distance along the track from ``start_m`` of the points s_m of a path, unwrapped over the finish line."""
    from hybrid_planner_ros.laps import wrap_gap

    return wrap_gap(s_m[0] - start_m, lap_m) + np.concatenate([[0.0], np.cumsum(wrap_gap(np.diff(s_m), lap_m))])


def _race_panels(fig, grid, data: dict) -> None:
    """Right of the map: the race in the race line's Frenet frame (d over the distance run, with the track
    edges and every ~10th IRP), the ego's gap to its nearest car along the track, and every car's speed."""
    from hybrid_planner_ros.nodes.conversions import track_msg_to_reference

    ref = track_msg_to_reference(data["track"]) if data["track"] is not None else None
    frenet_ax, gap_ax, speed_ax = (fig.add_subplot(grid[k, 1]) for k in range(3))
    rows = {}
    for agent, samples in sorted(data["paths"].items()):
        s, d = samples[:, 4].copy(), samples[:, 5].copy()
        if ref is not None and np.isnan(s).any():
            s, d = ref.to_frenet(samples[:, 1], samples[:, 2])
        rows[agent] = (samples[:, 0], s, d, samples[:, 3])
    if ref is None or not rows:
        frenet_ax.text(0.5, 0.5, "no Track recorded: no Frenet view", ha="center", transform=frenet_ax.transAxes)
    else:
        origin = min(rows.values(), key=lambda r: r[0][0])[1][0]  # the distance run counts from the first car's start
        lap = ref.length_m
        runs = {}
        for agent, (t_s, s, d, v) in rows.items():
            runs[agent] = _distance_run(s, origin, lap)
            frenet_ax.plot(runs[agent], d, lw=1.8, label=agent, zorder=3)

        def run_of(agent: str, t_s: float, s_path: np.ndarray) -> np.ndarray:
            """Distance run of the points s_path of a path that ``agent`` had at t_s (IRP, plan)."""
            run_now = float(np.interp(t_s, rows[agent][0], runs[agent]))
            s_now = origin + run_now
            return run_now + _distance_run(s_path, s_now, lap)

        low, high = frenet_ax.get_xlim()
        grid_run = np.linspace(low, high, 800)
        at = np.mod(origin + grid_run, lap)
        frenet_ax.fill_between(grid_run, -ref.interp(ref.w_right_m, at), ref.interp(ref.w_left_m, at), color="0.92", zorder=0)
        frenet_ax.axhline(0.0, color="0.6", ls="--", lw=0.8)
        ego = "ego" if "ego" in rows else next(iter(rows))
        for t_s, poses in data["irps"][:: max(1, len(data["irps"]) // 10)]:
            if len(poses) > 1:
                xy = np.array(poses)
                s_irp, d_irp = ref.to_frenet(xy[:, 0], xy[:, 1])
                frenet_ax.plot(run_of(ego, t_s, s_irp), d_irp, color="tab:green", alpha=0.3, lw=1.2, zorder=2)
        plans = [plan for plan in data["plans"] if plan[1] in rows and plan[2].size > 1]
        for t_s, agent, s_plan, d_plan in plans[:: max(1, len(plans) // 10)]:
            frenet_ax.plot(run_of(agent, t_s, s_plan), d_plan, color="k", ls="--", lw=0.8, alpha=0.6, zorder=4)
        if plans:
            frenet_ax.plot([], [], color="k", ls="--", lw=0.8, label="planned (every ~10th)")
        frenet_ax.set_xlim(low, high)
        frenet_ax.set_title("race-line frame: lateral offset d over the distance run (grey: track; green: IRP)", fontsize=9)
        frenet_ax.set_xlabel("distance along the race line from the first car's start [m]")
        frenet_ax.set_ylabel("d [m] (left +)")
        frenet_ax.legend(fontsize=7, loc="upper right")
        t_ego, s_ego = rows[ego][0], rows[ego][1]
        others = [a for a in rows if a != ego]
        if others:
            nearest = nearest_gap(t_ego, s_ego, [rows[a][:2] for a in others], lap)
            gap_ax.plot(t_ego - t_ego[0], nearest, color="tab:purple", lw=1.5)
            gap_ax.axhline(0.0, color="0.6", lw=0.8)
            for sign in (1, -1):
                gap_ax.axhline(sign * 5.2, color="tab:red", ls=":", lw=0.8)  # a car length: closer along s, the cars overlap
        gap_ax.set_title(f"{ego}: gap to the nearest car along the track (> 0: it is ahead; dotted: one car length)", fontsize=9)
        gap_ax.set_ylabel("gap [m]")
    for agent, (t_s, s, d, v) in rows.items():
        speed_ax.plot(t_s - t_s[0], v, lw=1.5, label=agent)
    speed_ax.set_title("speed", fontsize=9)
    speed_ax.set_xlabel("time [s]")
    speed_ax.set_ylabel("v [m/s]")
    gap_ax.set_xlabel("time [s]")
    speed_ax.legend(fontsize=7, loc="lower right")
