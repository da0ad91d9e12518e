"""Figures of the evaluation (matplotlib, Agg backend, PNG).

* ``plot_scenario``: like the paper's Fig. 4, on the unrolled track (s along the race line, d across it,
  lateral scale exaggerated): the driven paths of the ego and the opponent for each configuration, time
  marks every ``mark_every_s`` (labelled every second mark), the track edges, and for guided runs the IRP
  of a few instants (dashed, starting at the ego's position then; instants with a non-zero IRP are preferred); a last panel shows the ego's lead over
  the opponent [m] against time for every configuration.
* ``plot_runtime``: histograms of the planner cycle and of the theta optimisation + IRP per call.
* ``plot_ablation``: collisions and average dP against w_strat with their bootstrap 95 % intervals.
* ``plot_contacts``: where on the lap the ego's contacts happen, one panel per configuration: the track
  (race line, with its corners and braking zones of ``eval.contacts.lap_zone`` drawn over it), each contact
  at the ego's position, coloured by fault and with a marker per kind.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Sequence

import numpy as np

COLOURS = {"ego": "tab:blue", "opponent": "tab:red", "irp": "tab:green"}


def wrapped_title(title: str, fig, fontsize: float) -> str:
    """The title broken into lines that fit the figure's width (a long command in it ran off both edges)."""
    chars_per_line = int(fig.get_figwidth() * 72.0 / (0.55 * fontsize))  # about 0.55 em per character
    return "\n".join(textwrap.fill(line, chars_per_line) for line in title.split("\n"))


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finish(fig, plt, title: str, path: str | Path) -> Path:
    """Title, layout, save as PNG (110 dpi), close; returns the path."""
    fig.suptitle(wrapped_title(title, fig, 9), fontsize=9)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_scenario(
    path: str | Path, title: str, ref, runs: Sequence[tuple[str, dict, dict]], start_lead_m: float, mark_every_s: float = 1.0, irp_instants: int = 3
) -> Path:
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
        ax.fill_between(
            s_grid, -ref.interp(ref.w_right_m, np.mod(s_grid, length)), ref.interp(ref.w_left_m, np.mod(s_grid, length)), color="0.92", zorder=0
        )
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
                    ax.annotate(
                        f"{t[m]:.0f}",
                        (s_unwrapped[m, k], d[m, k]),
                        textcoords="offset points",
                        xytext=(0, 5 if k == 0 else -10),
                        fontsize=6,
                        color=COLOURS[name],
                        ha="center",
                    )
        irps = entry.get("irps") or []
        if irps:
            shaped = [k for k, rec in enumerate(irps) if np.max(np.abs(rec["d_m"])) > 0.05]  # instants with a non-zero IRP
            pool = shaped if shaped else list(range(len(irps)))
            pick = [pool[k] for k in np.unique(np.linspace(0, len(pool) - 1, min(irp_instants, len(pool))).round().astype(int))]
            for j, k in enumerate(pick):
                rec = irps[k]
                s_irp = s0 + np.mod(np.asarray(rec["s_m"]) - s0, length)
                inside = s_irp <= s_grid[-1]
                ax.plot(
                    s_irp[inside], np.asarray(rec["d_m"])[inside], ls="--", color=COLOURS["irp"], lw=1.0, alpha=0.9, label="IRP" if j == 0 else None
                )
                ax.annotate(
                    f"IRP t={rec['t_s']:.0f}", (s_irp[0], rec["d_m"][0]), fontsize=6, color=COLOURS["irp"], textcoords="offset points", xytext=(2, -9)
                )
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
    fig.suptitle(wrapped_title(title, fig, 10), fontsize=10)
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
    x = np.array([r["w_strat"] if r["w_strat"] > 0 else 10**-0.5 for r in fixed])
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    styles = ["-.", "--", ":", (0, (5, 1)), (0, (3, 1, 1, 1))]
    for ax, key, ci in ((axes[0], "collisions", "collisions_ci95"), (axes[1], "avg_delta_p", "avg_delta_p_ci95")):
        y = np.array([r[key] for r in fixed], dtype=float)
        lo = np.array([r[ci][0] for r in fixed])
        hi = np.array([r[ci][1] for r in fixed])
        ax.errorbar(x, y, yerr=[y - lo, hi - y], fmt="o-", capsize=3, label="ours, fixed w_strat (95 % bootstrap)")
        if paper:
            px = np.array([p["w_strat"] if p["w_strat"] > 0 else 10**-0.5 for p in paper])
            ax.plot(px, [p[key] for p in paper], "s--", color="0.5", label="paper Table II")
        for k, r in enumerate(level_rows):
            ax.axhline(r[key], color=f"C{k + 2}", lw=1.0, ls=styles[k % len(styles)], label=r["label"])
        ax.set_xscale("log")
        ax.set_xlabel("w_strat (w = 0 drawn at 0.3)")
        ax.set_ylabel(key)
        ax.legend(fontsize=6)
    return _finish(fig, plt, title, path)


def _stacked_positions(ref, contacts: Sequence[dict], cluster_m: float, spacing_m: float, ax) -> tuple[list[float], list[float]]:
    """Marker positions of ``contacts``: a lone contact at the ego's position, a cluster fanned out along the
    track's normal on the side away from the lap's centre, with a leader line and its s range written beside."""
    px = [float(c["ego_x_m"]) for c in contacts]
    py = [float(c["ego_y_m"]) for c in contacts]
    centre = np.array([np.mean(ref.x_m), np.mean(ref.y_m)])
    for group in _contact_clusters([float(c["ego_s_m"]) for c in contacts], ref.length_m, cluster_m):
        if len(group) < 2:
            continue
        s_mid = float(contacts[group[len(group) // 2]]["ego_s_m"])
        anchor = np.array([float(ref.interp(ref.x_m, s_mid)), float(ref.interp(ref.y_m, s_mid))])
        heading = float(ref.heading(np.array([s_mid]))[0])
        normal = np.array([-np.sin(heading), np.cos(heading)])
        if np.dot(normal, anchor - centre) < 0.0:
            normal = -normal
        for j, k in enumerate(sorted(group, key=lambda k: float(contacts[k]["ego_s_m"]))):
            px[k], py[k] = anchor + normal * spacing_m * (j + 1.2)
        end = anchor + normal * spacing_m * (len(group) + 0.6)
        ax.plot([anchor[0], end[0]], [anchor[1], end[1]], color="0.3", lw=0.7, zorder=4)
        s_values = [float(contacts[k]["ego_s_m"]) for k in group]
        ax.annotate(
            f"{len(group)} at s = {min(s_values):.0f}-{max(s_values):.0f} m",
            end,
            textcoords="offset points",
            xytext=(4 * np.sign(normal[0] or 1.0), 4),
            fontsize=7,
            ha="left" if normal[0] >= 0 else "right",
        )
    return px, py


def _draw_cluster_circles(ax, ref, contacts: Sequence[dict], cluster_m: float) -> None:
    """One circle per cluster of contacts along the lap at its middle contact's place: area ~ count, colour
    from blue (none at fault) to red (all at fault); the larger ones labelled 'n (k at fault)'."""
    groups = _contact_clusters([float(c["ego_s_m"]) for c in contacts], ref.length_m, cluster_m)
    cmap = _pyplot().get_cmap("coolwarm")
    total = max(len(contacts), 1)
    for group in groups:
        ordered = sorted(group, key=lambda k: float(contacts[k]["ego_s_m"]))
        middle = contacts[ordered[len(ordered) // 2]]
        fault = sum(bool(contacts[k]["at_fault"]) for k in group)
        ax.scatter(
            float(middle["ego_x_m"]),
            float(middle["ego_y_m"]),
            s=25.0 + 900.0 * len(group) / total,
            c=[cmap(fault / len(group))],
            edgecolors="k",
            linewidths=0.6,
            alpha=0.85,
            zorder=5,
        )
        if len(group) >= 0.05 * total:
            ax.annotate(
                f"{len(group)} ({fault} at fault)",
                (float(middle["ego_x_m"]), float(middle["ego_y_m"])),
                textcoords="offset points",
                xytext=(8, 6),
                fontsize=7,
                zorder=6,
            )


CONTACT_MARKERS = {"rear_end_by_ego": "^", "rear_ended": "v", "side": "s", "lateral_move": "D"}
FAULT_COLOURS = {True: "tab:red", False: "tab:blue"}
ZONE_COLOURS = {"corner": "tab:purple", "braking": "tab:orange"}


def _contact_clusters(s_m: Sequence[float], lap_m: float, gap_m: float) -> list[list[int]]:
    """Indices of the contacts grouped where consecutive ones (by s, around the lap) are within ``gap_m``."""
    order = list(np.argsort(np.asarray(s_m, dtype=float)))
    if not order:
        return []
    groups = [[order[0]]]
    for k in order[1:]:
        if s_m[k] - s_m[groups[-1][-1]] <= gap_m:
            groups[-1].append(k)
        else:
            groups.append([k])
    if len(groups) > 1 and s_m[groups[0][0]] + lap_m - s_m[groups[-1][-1]] <= gap_m:
        groups[0] = groups.pop() + groups[0]
    return groups


STACK_LIMIT = 40  # more contacts than this in a panel: clusters are drawn as one sized circle each, not fanned out
HIST_BIN_M = 50.0


def plot_contacts(
    path: str | Path, title: str, ref, panels: Sequence[tuple[str, Sequence[dict]]], zone_step_m: float = 5.0, cluster_m: float = 60.0
) -> Path:
    """panels: (label, classified contacts of ``eval.contacts.classified_contacts``) per configuration, one
    column each: the track with the contacts (a lone contact at the ego's position; contacts within
    ``cluster_m`` of each other along the lap stacked outwards beside their place, or, past STACK_LIMIT
    contacts in the panel, one circle per cluster with its area the count and its colour the at-fault share),
    and below it the contacts per HIST_BIN_M of the lap, at fault and not, over the lap's zones."""
    from matplotlib.lines import Line2D

    from hybrid_planner_ros.eval.contacts import lap_zone

    plt = _pyplot()
    cols = max(len(panels), 1)
    span_x, span_y = float(np.ptp(ref.x_m)), float(np.ptp(ref.y_m))
    panel_w = 6.5 if cols <= 2 else 5.0
    map_h = float(np.clip(panel_w * span_y / max(span_x, 1e-9), 3.0, 8.0)) + 0.6
    fig, axes = plt.subplots(2, cols, figsize=(panel_w * cols, map_h + 2.6 + 0.9), squeeze=False, gridspec_kw={"height_ratios": [map_h, 2.2]})
    s_grid = np.arange(0.0, ref.length_m, zone_step_m)
    zones = np.array([lap_zone(ref, float(s)) for s in s_grid])
    x, y = ref.interp(ref.x_m, s_grid), ref.interp(ref.y_m, s_grid)
    bins = np.arange(0.0, ref.length_m + HIST_BIN_M, HIST_BIN_M)
    peak = max([1] + [int(np.histogram([float(c["ego_s_m"]) for c in contacts], bins)[0].max()) for _, contacts in panels if contacts])
    for column, (label, contacts) in enumerate(panels):
        ax, hist = axes[0, column], axes[1, column]
        ax.plot(np.append(x, x[0]), np.append(y, y[0]), color="0.75", lw=3.0, zorder=1, solid_capstyle="round")
        for zone, colour in ZONE_COLOURS.items():
            masked = np.where(zones == zone, y, np.nan)
            ax.plot(x, masked, color=colour, lw=3.0, alpha=0.45, zorder=2, solid_capstyle="butt")
        ax.plot(x[0], y[0], marker="|", ms=14, mew=2, color="k", zorder=3)
        ax.annotate("s = 0", (x[0], y[0]), textcoords="offset points", xytext=(6, 6), fontsize=7)
        if len(contacts) > STACK_LIMIT:
            _draw_cluster_circles(ax, ref, contacts, cluster_m)
        else:
            px, py = _stacked_positions(ref, contacts, cluster_m, spacing_m=0.03 * max(span_x, span_y), ax=ax)
            for k, c in enumerate(contacts):
                ax.scatter(
                    px[k],
                    py[k],
                    marker=CONTACT_MARKERS[c["kind"]],
                    s=60,
                    c=FAULT_COLOURS[bool(c["at_fault"])],
                    edgecolors="k",
                    linewidths=0.6,
                    zorder=5,
                )
        at_fault = sum(bool(c["at_fault"]) for c in contacts)
        ax.set_title(f"{label}: {len(contacts)} contacts, {at_fault} at fault, {len(contacts) - at_fault} not", fontsize=9)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        for side in ax.spines.values():
            side.set_visible(False)
        s_fault = [float(c["ego_s_m"]) for c in contacts if c["at_fault"]]
        s_other = [float(c["ego_s_m"]) for c in contacts if not c["at_fault"]]
        for zone, colour in ZONE_COLOURS.items():
            hist.fill_between(s_grid, 0, peak * 1.1, where=zones == zone, color=colour, alpha=0.15, lw=0, step="mid")
        hist.hist([s_fault, s_other], bins=bins, stacked=True, color=[FAULT_COLOURS[True], FAULT_COLOURS[False]])
        hist.set_xlim(0.0, ref.length_m)
        hist.set_ylim(0.0, peak * 1.1)
        hist.set_xlabel("s of the ego at the contact [m]", fontsize=8)
        hist.set_ylabel(f"contacts per {HIST_BIN_M:.0f} m", fontsize=8)
        hist.tick_params(labelsize=7)
    handles = [Line2D([], [], ls="", marker=m, color="0.5", markeredgecolor="k", ms=7, label=k.replace("_", " ")) for k, m in CONTACT_MARKERS.items()]
    handles += [
        Line2D([], [], ls="", marker="o", color=FAULT_COLOURS[f], ms=7, label="ego at fault" if f else "ego not at fault") for f in (True, False)
    ]
    handles += [Line2D([], [], color=c, lw=3, alpha=0.6, label=f"{z} zone") for z, c in ZONE_COLOURS.items()]
    handles.append(Line2D([], [], color="0.75", lw=3, label="straight"))
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 9), fontsize=8, frameon=False)
    if any(len(contacts) > STACK_LIMIT for _, contacts in panels):
        fig.text(
            0.5,
            0.035,
            f"Maps with more than {STACK_LIMIT} contacts: one circle per cluster (contacts within {cluster_m:.0f} m along "
            "the lap), area ~ count, colour = the share at fault (blue: none, red: all).",
            ha="center",
            fontsize=8,
        )
    fig.suptitle(wrapped_title(title, fig, 9), fontsize=9)
    fig.tight_layout(rect=(0, 0.06, 1, 0.98))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
