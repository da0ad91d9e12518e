"""What is in a bag: its topics, counts, duration and rates (``bag_info``), and every topic as a CSV
(``export_csv``, nested fields flattened). Used by hybrid-bag info and export."""

from __future__ import annotations

import csv
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from hybrid_planner_ros.bag.reading import BagError, UndecodableMessage, decode, open_reader, read_messages


def bag_info(path: str | Path) -> dict:
    reader = open_reader(path)
    try:
        duration_s = reader.duration / 1e9 if reader.message_count else 0.0
        topics = {}
        for conn in reader.connections:
            topics[conn.topic] = {
                "type": conn.msgtype,
                "count": conn.msgcount,
                "rate_hz": round(conn.msgcount / duration_s, 3) if duration_s > 0 else None,
            }
        return {
            "path": str(path),
            "messages": reader.message_count,
            "duration_s": round(duration_s, 3),
            "start_ns": reader.start_time if reader.message_count else None,
            "topics": topics,
        }
    finally:
        reader.close()


def flatten(value, prefix: str = "") -> dict:
    """Nested message -> {dotted.name: scalar}; sequences become JSON text (numbers) or their length."""
    out = {}
    if hasattr(value, "__dataclass_fields__"):
        for name in value.__dataclass_fields__:
            if name == "__msgtype__":
                continue
            out.update(flatten(getattr(value, name), f"{prefix}{name}."))
    elif isinstance(value, np.ndarray):
        out[prefix[:-1]] = json.dumps(value.tolist())
    elif isinstance(value, (list, tuple)):
        out[prefix[:-1] + ".len"] = len(value)
    else:
        out[prefix[:-1]] = value
    return out


def export_csv(path: str | Path, out_dir: str | Path) -> tuple[dict, dict]:
    """One CSV per topic in ``out_dir``; returns (rows per topic, skipped). A message whose type is not known
    here skips its topic, one whose data does not decode is skipped alone: ``skipped`` maps a topic to
    {"messages": n, "reason": text}. If the bag itself cannot be read to its end, the CSVs of this export are
    removed and BagError raised (no partial export is left behind)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files, writers = {}, {}
    counts: defaultdict[str, int] = defaultdict(int)
    skipped: dict[str, dict] = {}
    try:
        for topic, msgtype, timestamp, raw in read_messages(path):
            try:
                message = decode(raw, msgtype)
            except UndecodableMessage as err:
                entry = skipped.setdefault(topic, {"messages": 0, "reason": str(err)})
                entry["messages"] += 1
                continue
            row = {"timestamp_ns": timestamp, **flatten(message)}
            if topic not in writers:
                name = topic.strip("/").replace("/", "__") or "root"
                files[topic] = open(out_dir / f"{name}.csv", "w", newline="")
                writers[topic] = csv.DictWriter(files[topic], fieldnames=list(row), extrasaction="ignore")
                writers[topic].writeheader()
            writers[topic].writerow(row)
            counts[topic] += 1
    except BagError:
        for f in files.values():
            f.close()
            Path(f.name).unlink(missing_ok=True)
        files = {}
        raise
    finally:
        for f in files.values():
            f.close()
    return dict(counts), skipped
