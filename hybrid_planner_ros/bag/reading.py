"""Reading bags: finished ones through rosbags, killed (unfinished) MCAP files by stream-reading their chunks."""

from __future__ import annotations

import shutil
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import Reader, ReaderError
from rosbags.rosbag2.metadata import parse_qos

from hybrid_planner_ros.bag.typestore import project_typestore, types_from_ros2msg_schema, typestore_with
from hybrid_planner_ros.bag.writer import SplitBagWriter, TopicSpec, make_qos


class BagError(ValueError):
    """A bag is missing, not a rosbag2 bag, or unreadable; the message names the path."""


def _repair_hint(path: Path, err: Exception) -> str:
    """A pointer to ``hybrid-bag repair`` for errors that a cut-off file gives."""
    text = str(err).lower()
    cut = any(word in text for word in ("magic", "truncat", "end of file", "unexpected end", "eof", "summary"))
    return f"; the file looks cut off: `hybrid-bag repair {path} OUT` recovers its complete chunks" if cut else ""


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
    except (ReaderError, OSError, ValueError, KeyError, EOFError) as err:
        raise BagError(f"{path}: cannot read bag: {err}{_repair_hint(path, err)}") from None
    return reader


def read_messages(path: str | Path, topics: list[str] | None = None) -> Iterator[tuple[str, str, int, bytes]]:
    """Yield (topic, msgtype, timestamp_ns, raw CDR bytes) in log-time order."""
    reader = open_reader(path)
    try:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, timestamp, raw in reader.messages(connections=conns):
            yield conn.topic, conn.msgtype, timestamp, raw
    except (ReaderError, OSError, ValueError, EOFError) as err:
        raise BagError(f"{path}: corrupt bag: {err}{_repair_hint(Path(path), err)}") from None
    finally:
        reader.close()


def deserialize(raw: bytes, msgtype: str):
    """Decode CDR with the project's type store (standard and hybrid_planner_msgs types)."""
    return project_typestore().deserialize_cdr(raw, msgtype)


class UndecodableMessage(ValueError):
    """A message whose type is unknown (``unknown_type``) or whose data does not decode as its type."""

    def __init__(self, msgtype: str, reason: str, unknown_type: bool) -> None:
        super().__init__(f"{msgtype}: {reason}")
        self.unknown_type = unknown_type


def decode(raw: bytes, msgtype: str):
    """``deserialize``, with every failure as UndecodableMessage (rosbags raises several kinds)."""
    store = project_typestore()
    if msgtype not in store.fielddefs:
        raise UndecodableMessage(msgtype, "type not known here", True)
    try:
        return store.deserialize_cdr(raw, msgtype)
    except Exception as err:  # damaged CDR: struct.error, IndexError, UnicodeDecodeError, ValueError, ...
        raise UndecodableMessage(msgtype, f"damaged data ({type(err).__name__}: {err})", False) from None


@dataclass(frozen=True)
class RepairReport:
    source: Path
    output: Path
    messages: int
    topics: dict
    stopped_early: str | None  # why stream reading stopped before the end of the file, if it did
    skipped_topics: dict  # topic -> why its messages were not copied (a type that cannot be written)


def repair_mcap(source: str | Path, output: str | Path) -> RepairReport:
    """Rewrite an unfinished MCAP (no summary, no metadata.yaml: a recorder killed by SIGKILL) as a finished bag.

    The file is stream-read from the start; every complete chunk's messages are kept, in order. Reading
    stops at the first truncated or corrupt record (the chunk being written when the process died), so
    what is lost is that last, incomplete chunk. Topic types come from the schemas (a type this project does
    not know is read from the file's own schema), QoS from the channels' ``offered_qos_profiles`` metadata.
    A topic whose type still cannot be written is skipped and reported, the copy goes on. BagError when
    nothing at all was recovered (the empty output is removed).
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
    skipped: dict[str, str] = {}
    extra_types: dict = {}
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
                            skipped[record.topic] = "no schema for its channel"
                            continue
                        qos_text = record.metadata.get("offered_qos_profiles", "")
                        qos = parse_qos(qos_text) if qos_text else []
                        spec = TopicSpec(record.topic, schema.name, qos[0] if qos else make_qos(True, False))
                        reason = _add_repaired_topic(writer, spec, schema, extra_types)
                        if reason:
                            skipped[record.topic] = reason
                    elif isinstance(record, Message):
                        channel = channels.get(record.channel_id)
                        if channel is None or channel.topic not in writer.topics:
                            continue
                        writer.write(channel.topic, record.log_time, record.data)
                        counts[channel.topic] = counts.get(channel.topic, 0) + 1
            except (McapError, EOFError, ValueError, OSError, struct.error) as err:  # a record cut off mid-way
                stopped = f"{type(err).__name__}: {err}"
    finally:
        writer.close()
    if not counts:
        shutil.rmtree(output, ignore_errors=True)
        why = f" (reading stopped: {stopped})" if stopped else ""
        raise BagError(f"{source}: no message could be recovered{why}; nothing was written")
    return RepairReport(source, Path(output), sum(counts.values()), counts, stopped, skipped)


def _add_repaired_topic(writer: SplitBagWriter, spec: TopicSpec, schema: Schema, extra: dict) -> str | None:
    """Add ``spec`` to the writer, first teaching its type store the schema's types when it does not know
    them (collected in ``extra``); the reason when the topic cannot be written, else None."""
    if spec.msgtype not in writer.typestore.fielddefs:
        if schema.encoding != "ros2msg":
            return f"type {spec.msgtype} with a {schema.encoding or 'missing'} schema, not ros2msg"
        try:
            extra.update(types_from_ros2msg_schema(spec.msgtype, schema.data.decode()))
            writer.typestore = typestore_with(extra)
        except Exception as err:  # rosbags' parser raises its own errors for a malformed definition
            return f"type {spec.msgtype}: its schema does not parse ({type(err).__name__}: {err})"
    try:
        writer.add_topic(spec)
    except ValueError as err:
        return str(err)
    return None
