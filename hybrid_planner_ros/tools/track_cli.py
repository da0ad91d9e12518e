"""hybrid-track: compute our safe race lines and compare lap times with the TUM line.

  hybrid-track raceline [--track NAME ...] [--out-dir DIR]   write racelines_safe/<NAME>.csv
  hybrid-track laptimes [--track NAME ...] [--json FILE]      lap times of both lines, same speed profile
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from hybrid_planner_ros.paths import config_dir
from hybrid_planner_ros.track import TrackFileError, load_centerline, load_track, vendored_track_names
from hybrid_planner_ros.track.io import vendored_paths
from hybrid_planner_ros.track.raceline import safe_raceline
from hybrid_planner_ros.track.speed_profile import lap_time_s
from hybrid_planner_ros.vehicle import ConfigError, load_vehicle

CLEARANCE_M = 0.5


def write_raceline_csv(path: Path, line: np.ndarray, comment: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = "\n".join(f"{x:.6f},{y:.6f}" for x, y in line)
    path.write_text(f"# x_m,y_m\n# {comment}\n{rows}\n")


def cmd_raceline(args: argparse.Namespace) -> int:
    vehicle = load_vehicle(args.vehicle)
    out_dir = Path(args.out_dir) if args.out_dir else config_dir() / "tracks" / "racelines_safe"
    for name in args.track or vendored_track_names():
        centre_path, _ = vendored_paths(name, "tum")
        line, qp_margin, achieved = safe_raceline(load_centerline(centre_path), vehicle.width_m, CLEARANCE_M)
        comment = (f"minimum-curvature QP (hybrid-track raceline), QP margin {qp_margin:.3f} m, "
                   f"min edge distance {achieved:.3f} m for a {vehicle.width_m} m car")
        write_raceline_csv(out_dir / f"{name}.csv", line, comment)
        print(f"{name}: {line.shape[0]} points, min edge distance {achieved:.3f} m -> {out_dir / (name + '.csv')}")
    return 0


def cmd_laptimes(args: argparse.Namespace) -> int:
    vehicle = load_vehicle(args.vehicle)
    report = {"vehicle": vehicle.name, "required_edge_distance_m": 0.5 * vehicle.width_m + CLEARANCE_M, "tracks": {}}
    for name in args.track or vendored_track_names():
        entry = {}
        for kind in ("tum", "safe"):
            ref = load_track(name, vehicle=vehicle, raceline=kind)
            entry[kind] = {
                "lap_time_s": round(lap_time_s(ref.v_ref_mps, ref.ds_m), 3),
                "length_m": round(ref.length_m, 2),
                "min_edge_distance_m": round(float(min(ref.w_left_m.min(), ref.w_right_m.min())), 3),
                "max_abs_curvature_1pm": round(float(np.abs(ref.kappa_1pm).max()), 4),
                "v_min_mps": round(float(ref.v_ref_mps.min()), 2),
                "v_max_mps": round(float(ref.v_ref_mps.max()), 2),
            }
        report["tracks"][name] = entry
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
        p.add_argument("--track", action="append", help="vendored track name (repeatable; default: all)")
        p.add_argument("--vehicle", help="vehicle YAML (default: config/vehicle_eav24.yaml)")
        p.set_defaults(func=func)
        if name == "raceline":
            p.add_argument("--out-dir", help="where to write <NAME>.csv (default: config/tracks/racelines_safe)")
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
