"""hybrid-track: compute our safe race lines and compare lap times with the TUM line.

  hybrid-track raceline [--track TRACK ...] [--out-dir DIR]   write racelines_safe/<NAME>.csv
  hybrid-track laptimes [--track TRACK ...] [--json FILE]      lap times of both lines, same speed profile

TRACK is a vendored name or the path of a centre-line CSV (x_m,y_m,w_tr_right_m,w_tr_left_m). The safe line
of a CSV track goes to the cache (docs/track.md) and, with --out-dir, to DIR/<stem>.csv; it has no TUM line.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from hybrid_planner_ros.paths import config_dir
from hybrid_planner_ros.track import TrackFileError, load_centerline, resolve_track, vendored_track_names
from hybrid_planner_ros.track.io import vendored_paths, write_raceline_csv
from hybrid_planner_ros.track.raceline import SAFE_CLEARANCE_M, safe_raceline
from hybrid_planner_ros.track.resolve import cached_safe_raceline, centerline_file, is_vendored, safe_line_comment
from hybrid_planner_ros.track.speed_profile import lap_time_s
from hybrid_planner_ros.vehicle import ConfigError, load_vehicle


def cmd_raceline(args: argparse.Namespace) -> int:
    vehicle = load_vehicle(args.vehicle)
    for track in args.track or vendored_track_names():
        if not is_vendored(track):
            line, cache_file = cached_safe_raceline(centerline_file(track), vehicle.width_m)
            out = Path(args.out_dir) / f"{Path(track).stem}.csv" if args.out_dir else cache_file
            if args.out_dir:
                write_raceline_csv(out, line, f"safe race line of {track} (hybrid-track raceline; cached as {cache_file.name})")
            print(f"{track}: {line.shape[0]} points -> {out}")
            continue
        out_dir = Path(args.out_dir) if args.out_dir else config_dir() / "tracks" / "racelines_safe"
        centre_path, _ = vendored_paths(track, "tum")
        line, qp_margin, achieved = safe_raceline(load_centerline(centre_path), vehicle.width_m, SAFE_CLEARANCE_M)
        write_raceline_csv(out_dir / f"{track}.csv", line, safe_line_comment(qp_margin, achieved, vehicle.width_m))
        print(f"{track}: {line.shape[0]} points, min edge distance {achieved:.3f} m -> {out_dir / (track + '.csv')}")
    return 0


def cmd_laptimes(args: argparse.Namespace) -> int:
    vehicle = load_vehicle(args.vehicle)
    tracks: dict[str, dict[str, dict[str, float | str]]] = {}
    report = {"vehicle": vehicle.name, "required_edge_distance_m": 0.5 * vehicle.width_m + SAFE_CLEARANCE_M, "tracks": tracks}
    for name in args.track or vendored_track_names():
        entry: dict[str, dict[str, float | str]] = {}
        for kind in ("tum", "safe") if is_vendored(name) else ("safe",):
            try:
                ref = resolve_track(name, vehicle=vehicle, raceline=kind)
            except TrackFileError as err:
                if kind != "tum":
                    raise
                entry[kind] = {"error": str(err)}  # TUM's line for a point-like car can leave our track model (Austin)
                continue
            entry[kind] = {
                "lap_time_s": round(lap_time_s(ref.v_ref_mps, ref.ds_m), 3),
                "length_m": round(ref.length_m, 2),
                "min_edge_distance_m": round(float(min(ref.w_left_m.min(), ref.w_right_m.min())), 3),
                "max_abs_curvature_1pm": round(float(np.abs(ref.kappa_1pm).max()), 4),
                "v_min_mps": round(float(ref.v_ref_mps.min()), 2),
                "v_max_mps": round(float(ref.v_ref_mps.max()), 2),
            }
        tracks[ref.name] = entry
    text = json.dumps(report, indent=2)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="hybrid-track", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    for name, func in (("raceline", cmd_raceline), ("laptimes", cmd_laptimes)):
        p = sub.add_parser(name)
        p.add_argument("--track", action="append", help="vendored track name or centre-line CSV path (repeatable; default: all vendored)")
        p.add_argument("--vehicle", help="vehicle YAML (default: config/vehicle_eav24.yaml)")
        p.set_defaults(func=func)
        if name == "raceline":
            p.add_argument("--out-dir", help="where to write <NAME>.csv (default: config/tracks/racelines_safe; CSV tracks: the cache)")
        else:
            p.add_argument("--json", help="also write the report to this file")
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (TrackFileError, ConfigError) as err:
        print(f"hybrid-track: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
