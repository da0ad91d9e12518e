"""Reading bags: finished ones through rosbags, killed (unfinished) MCAP files by stream-reading their chunks."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import Reader, ReaderError
from rosbags.rosbag2.metadata import parse_qos

from hybrid_planner_ros.bag.typestore import project_typestore
from hybrid_planner_ros.bag.writer import SplitBagWriter, TopicSpec, make_qos


class BagError(ValueError):
    """A bag is missing, not a rosbag2 bag, or unreadable; the message names the path."""


def open_reader(path: str | Path) -> Reader:
    """An opened rosbags Reader, or BagError with a message a user can act on."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag")
    if path.is_dir() and not (path / "metadata.yaml").exists():
        mcaps = list(path.glob("*.mcap"))
        hint = f"; it has {mcaps[0].name} without metadata: run `hybrid-bag repair {path}`" if mcaps else ""
        raise BagError(f"{path}: not a finished rosbag2 bag (no metadata.yaml){hint}")
    try:
        reader = Reader(path)
        reader.open()
    except (ReaderError, OSError, ValueError, KeyError) as err:
        raise BagError(f"{path}: cannot read bag: {err}") from None
    return reader


def read_messages(path: str | Path, topics: list[str] | None = None):
    """Yield (topic, msgtype, timestamp_ns, raw CDR bytes) in log-time order."""
    reader = open_reader(path)
    try:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, timestamp, raw in reader.messages(connections=conns):
            yield conn.topic, conn.msgtype, timestamp, raw
    except (ReaderError, OSError, ValueError) as err:
        raise BagError(f"{path}: corrupt bag: {err}") from None
    finally:
        reader.close()


def deserialize(raw: bytes, msgtype: str):
    """Decode CDR with the project's type store (standard and hybrid_planner_msgs types)."""
    return project_typestore().deserialize_cdr(raw, msgtype)


@dataclass(frozen=True)
class RepairReport:
    source: Path
    output: Path
    messages: int
    topics: dict
    stopped_early: str | None  # why stream reading stopped before the end of the file, if it did


def repair_mcap(source: str | Path, output: str | Path) -> RepairReport:
    """Rewrite an unfinished MCAP (no summary, no metadata.yaml: a recorder killed by SIGKILL) as a finished bag.

    The file is stream-read from the start; every complete chunk's messages are kept, in order. Reading
    stops at the first truncated or corrupt record (the chunk being written when the process died), so
    what is lost is that last, incomplete chunk. Topic types come from the schemas, QoS from the channels'
    ``offered_qos_profiles`` metadata.
    """
    source = Path(source)
    if source.is_dir():
        files = sorted(source.glob("*.mcap"))
        if not files:
            raise BagError(f"{source}: no .mcap file to repair")
        source = files[0]
    if not source.is_file():
        raise BagError(f"{source}: no such file")
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    counts: dict[str, int] = {}
    writer = SplitBagWriter(output)
    stopped = None
    try:
        with open(source, "rb") as stream:
            try:
                for record in StreamReader(stream, skip_magic=False).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record
                    elif isinstance(record, Channel):
                        channels[record.id] = record
                        schema = schemas.get(record.schema_id)
                        if schema is None:
                            continue
                        qos_text = record.metadata.get("offered_qos_profiles", "")
                        qos = parse_qos(qos_text) if qos_text else []
                        writer.add_topic(TopicSpec(record.topic, schema.name, qos[0] if qos else make_qos(True, False)))
                    elif isinstance(record, Message):
                        channel = channels.get(record.channel_id)
                        if channel is None or channel.topic not in writer.topics:
                            continue
                        writer.write(channel.topic, record.log_time, record.data)
                        counts[channel.topic] = counts.get(channel.topic, 0) + 1
            except (McapError, EOFError, ValueError, OSError) as err:
                stopped = f"{type(err).__name__}: {err}"
    finally:
        writer.close()
    return RepairReport(source, Path(output), sum(counts.values()), counts, stopped)
