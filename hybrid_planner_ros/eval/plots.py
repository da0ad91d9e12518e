"""Figures of the evaluation (matplotlib, Agg backend, PNG).

* ``plot_scenario``: like the paper's Fig. 4, on the unrolled track (s along the race line, d across it,
  lateral scale exaggerated): the driven paths of the ego and the opponent for each configuration, time
  marks every ``mark_every_s`` (labelled every second mark), the track edges, and for guided runs the IRP
  of a few instants (dashed, starting at the ego's position then; instants with a non-zero IRP are preferred); a last panel shows the ego's lead over
  the opponent [m] against time for every configuration.
* ``plot_runtime``: histograms of the planner cycle and of the theta optimisation + IRP per call.
* ``plot_ablation``: collisions and average dP against w_strat with their bootstrap 95 % intervals.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

COLOURS = {"ego": "tab:blue", "opponent": "tab:red", "irp": "tab:green"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finish(fig, plt, title: str, path: str | Path) -> Path:
    """Title, layout, save as PNG (110 dpi), close; returns the path."""
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_scenario(path: str | Path, title: str, ref, runs: Sequence[tuple[str, dict, dict]], start_lead_m: float,
                  mark_every_s: float = 1.0, irp_instants: int = 3) -> Path:
    """runs: (label, cache entry with 'log' and optional 'irps', outcome dict) per configuration."""
    plt = _pyplot()
    fig, axes = plt.subplots(len(runs) + 1, 1, figsize=(12, 2.6 * len(runs) + 2.6), squeeze=False)
    axes = axes[:, 0]
    length = ref.length_m
    s0 = float(np.min(np.asarray(runs[0][1]["log"]["s_m"])[0])) - 20.0
    unwrapped = [s0 + np.mod(np.asarray(entry["log"]["s_m"]) - s0, length) for _, entry, _ in runs]  # within one lap of s0
    s_grid = np.linspace(min(u.min() for u in unwrapped) - 10.0, max(u.max() for u in unwrapped) + 10.0, 600)
    for ax, (label, entry, outcome), s_unwrapped in zip(axes, runs, unwrapped):
        log = entry["log"]
        t = np.asarray(log["t_s"])
        d = np.asarray(log["d_m"])
        ax.fill_between(s_grid, -ref.interp(ref.w_right_m, np.mod(s_grid, length)), ref.interp(ref.w_left_m, np.mod(s_grid, length)),
                        color="0.92", zorder=0)
        ax.plot(s_grid, ref.interp(ref.w_left_m, np.mod(s_grid, length)), color="0.4", lw=0.8)
        ax.plot(s_grid, -ref.interp(ref.w_right_m, np.mod(s_grid, length)), color="0.4", lw=0.8)
        ax.axhline(0.0, color="0.7", lw=0.6, ls=":")
        step = max(int(round(mark_every_s / float(t[1] - t[0]))), 1)
        for k, name in enumerate(("ego", "opponent")):
            ax.plot(s_unwrapped[:, k], d[:, k], color=COLOURS[name], lw=1.5, label=name)
            marks = np.arange(0, t.size, step)
            ax.plot(s_unwrapped[marks, k], d[marks, k], "o", color=COLOURS[name], ms=3)
            for j, m in enumerate(marks):
                if j % 2 == 0:
                    ax.annotate(f"{t[m]:.0f}", (s_unwrapped[m, k], d[m, k]), textcoords="offset points",
                                xytext=(0, 5 if k == 0 else -10), fontsize=6, color=COLOURS[name], ha="center")
        irps = entry.get("irps") or []
        if irps:
            shaped = [k for k, rec in enumerate(irps) if np.max(np.abs(rec["d_m"])) > 0.05]  # instants with a non-zero IRP
            pool = shaped if shaped else list(range(len(irps)))
            pick = [pool[k] for k in np.unique(np.linspace(0, len(pool) - 1, min(irp_instants, len(pool))).round().astype(int))]
            for j, k in enumerate(pick):
                rec = irps[k]
                s_irp = s0 + np.mod(np.asarray(rec["s_m"]) - s0, length)
                inside = s_irp <= s_grid[-1]
                ax.plot(s_irp[inside], np.asarray(rec["d_m"])[inside], ls="--", color=COLOURS["irp"], lw=1.0, alpha=0.9, label="IRP" if j == 0 else None)
                ax.annotate(f"IRP t={rec['t_s']:.0f}", (s_irp[0], rec["d_m"][0]), fontsize=6, color=COLOURS["irp"],
                            textcoords="offset points", xytext=(2, -9))
        ax.set_xlim(s_grid[0], s_grid[-1])
        from hybrid_planner_ros.eval.studies import outcome_text

        verdict = outcome_text(outcome) + (", collision" if outcome["collision"] else ", no collision")
        ax.set_title(f"{label}: {verdict}", fontsize=9)
        ax.set_ylabel("d [m]")
        ax.legend(loc="upper right", fontsize=7)
    ax = axes[-1]
    for label, entry, _ in runs:
        log = entry["log"]
        progress = np.asarray(log["progress_m"])
        ax.plot(log["t_s"], start_lead_m + progress[:, 0] - progress[:, 1], label=label)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("ego lead [m]")
    ax.legend(fontsize=7)
    axes[-2].set_xlabel("s along the race line [m] (time marks every 1 s, labels in s)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_runtime(path: str | Path, series: Sequence[tuple[str, np.ndarray]], title: str) -> Path:
    """One histogram panel per (label, samples [ms]); the x range is cut at the 99.9th percentile."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(series), figsize=(4.2 * len(series), 3.2), squeeze=False)
    for ax, (label, values) in zip(axes[0], series):
        v = np.asarray(values, dtype=float)
        if v.size:
            top = float(np.percentile(v, 99.9))
            ax.hist(np.clip(v, None, top), bins=80, color="tab:blue")
            for q, ls in ((50, "-"), (95, "--"), (99, ":")):
                ax.axvline(np.percentile(v, q), color="k", ls=ls, lw=0.8, label=f"p{q} {np.percentile(v, q):.2f} ms")
            ax.legend(fontsize=7)
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("ms")
    return _finish(fig, plt, title, path)


def plot_ablation(path: str | Path, line_rows: Sequence[dict], level_rows: Sequence[dict], title: str, paper: Sequence[dict] = ()) -> Path:
    """Collisions and avg dP against w_strat for ``line_rows`` (fixed weights; w = 0 drawn at 10^-0.5 on the
    log axis) with their bootstrap 95 % intervals; ``level_rows`` (schedules, variants) as horizontal lines."""
    plt = _pyplot()
    fixed = sorted(line_rows, key=lambda r: r["w_strat"])
    x = np.array([r["w_strat"] if r["w_strat"] > 0 else 10 ** -0.5 for r in fixed])
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    styles = ["-.", "--", ":", (0, (5, 1)), (0, (3, 1, 1, 1))]
    for ax, key, ci in ((axes[0], "collisions", "collisions_ci95"), (axes[1], "avg_delta_p", "avg_delta_p_ci95")):
        y = np.array([r[key] for r in fixed], dtype=float)
        lo = np.array([r[ci][0] for r in fixed])
        hi = np.array([r[ci][1] for r in fixed])
        ax.errorbar(x, y, yerr=[y - lo, hi - y], fmt="o-", capsize=3, label="ours, fixed w_strat (95 % bootstrap)")
        if paper:
            px = np.array([p["w_strat"] if p["w_strat"] > 0 else 10 ** -0.5 for p in paper])
            ax.plot(px, [p[key] for p in paper], "s--", color="0.5", label="paper Table II")
        for k, r in enumerate(level_rows):
            ax.axhline(r[key], color=f"C{k + 2}", lw=1.0, ls=styles[k % len(styles)], label=r["label"])
        ax.set_xscale("log")
        ax.set_xlabel("w_strat (w = 0 drawn at 0.3)")
        ax.set_ylabel(key)
        ax.legend(fontsize=6)
    return _finish(fig, plt, title, path)
