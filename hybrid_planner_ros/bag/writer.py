"""rosbag2-layout MCAP bags written from serialized (CDR) messages, split by size or duration.

Without limits one bag is written at ``path``. With a size or duration limit the recording is a series of
complete bags ``path_000``, ``path_001``, ... each with its own metadata.yaml (a split is closed, and so
finished, when the next one starts), so a crash loses at most the split that was open.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import struct

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter, write_channel
from rosbags.typesys.store import Typestore

from hybrid_planner_ros.bag.typestore import project_typestore

_FOREVER = QosTime(sec=0x7FFFFFFF, nsec=0xFFFFFFFF)
ROS_DISTRO = "jazzy"  # what rosbag2 writes as ros_distro; rosbags writes its own name there


def _mcap_string(text: str) -> bytes:
    data = text.encode()
    return struct.pack("<I", len(data)) + data


class _Rosbag2McapWriter(McapWriter):
    """rosbags' MCAP storage with two fields as rosbag2 (jazzy) writes them: each channel's metadata holds
    ``topic_type_hash`` (RIHS01) next to ``offered_qos_profiles``, and the embedded bag metadata names the
    distribution. The rest (chunks, schemas, summary) is rosbags' own."""

    def add_connection(self, connection, offered_qos_profiles: str) -> None:
        start = self.chunk.bio.tell()
        super().add_connection(connection, offered_qos_profiles)
        if not connection.digest:
            return
        # The channel record just written (last in the open chunk) is written again with the hash in its map;
        # the summary at close is written from self.channels, so it carries the hash too.
        channel = self.channels[-1]
        extra = _mcap_string("topic_type_hash") + _mcap_string(connection.digest)
        self.channels[-1] = channel._replace(metadata=channel.metadata + extra)
        self.chunk.bio.seek(start)
        self.chunk.bio.truncate()
        write_channel(self.chunk.bio, self.channels[-1], self.schemas)

    def close(self, version: int, metadata: str) -> None:
        super().close(version, metadata.replace("ros_distro: rosbags", f"ros_distro: {ROS_DISTRO}"))


class _Rosbag2Writer(Writer):
    STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: _Rosbag2McapWriter}


def make_qos(reliable: bool, transient_local: bool, depth: int = 1) -> Qos:
    """A QoS profile as stored in a bag's metadata (offered_qos_profiles)."""
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=depth,
        reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        durability=QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
        deadline=_FOREVER,
        lifespan=_FOREVER,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=_FOREVER,
        avoid_ros_namespace_conventions=False,
    )


@dataclass(frozen=True)
class TopicSpec:
    name: str
    msgtype: str  # e.g. "nav_msgs/msg/Path"
    qos: Qos


class SplitBagWriter:
    """Writes serialized messages; ``close()`` finishes the open bag (summary, metadata.yaml)."""

    def __init__(self, path: str | Path, split_max_bytes: int = 0, split_max_duration_ns: int = 0, typestore: Typestore | None = None) -> None:
        self.base = Path(path)
        self.split_max_bytes = int(split_max_bytes)
        self.split_max_duration_ns = int(split_max_duration_ns)
        self.splitting = self.split_max_bytes > 0 or self.split_max_duration_ns > 0
        self.typestore = typestore if typestore is not None else project_typestore()
        self.topics: dict[str, TopicSpec] = {}
        self.paths: list[Path] = []
        self.message_count = 0
        self._writer: Writer | None = None
        self._connections: dict = {}
        self._split_bytes = 0
        self._split_start_ns: int | None = None
        first = self._split_path(0)
        if first.exists():
            raise FileExistsError(f"bag {first} exists already; choose another output path")

    def _split_path(self, index: int) -> Path:
        return self.base.with_name(f"{self.base.name}_{index:03d}") if self.splitting else self.base

    def add_topic(self, spec: TopicSpec) -> None:
        """Declare a topic; its type must be in the type store (ValueError otherwise)."""
        if spec.name in self.topics:
            return
        if spec.msgtype not in self.typestore.fielddefs:
            raise ValueError(f"unknown message type {spec.msgtype!r} for topic {spec.name}")
        self.topics[spec.name] = spec
        if self._writer is not None:
            self._add_connection(self._writer, spec)

    def _add_connection(self, writer: Writer, spec: TopicSpec) -> None:
        self._connections[spec.name] = writer.add_connection(
            spec.name, spec.msgtype, typestore=self.typestore, serialization_format="cdr", offered_qos_profiles=[spec.qos]
        )

    def _open(self) -> Writer:
        """Open the next bag of the split; returns its writer (also in _writer)."""
        path = self._split_path(len(self.paths))
        path.parent.mkdir(parents=True, exist_ok=True)
        writer = self._writer = _Rosbag2Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
        self.paths.append(path)
        self._connections = {}
        for spec in self.topics.values():
            self._add_connection(writer, spec)
        self._split_bytes = 0
        self._split_start_ns = None
        return writer

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Append one serialized message (the topic must have been added)."""
        writer = self._writer
        if writer is None:
            writer = self._open()
        elif self.splitting and self._split_full(timestamp_ns):
            self._finish(writer)
            writer = self._open()
        if self._split_start_ns is None:
            self._split_start_ns = timestamp_ns
        writer.write(self._connections[topic], int(timestamp_ns), bytes(data))
        self._split_bytes += len(data)
        self.message_count += 1

    def _split_full(self, timestamp_ns: int) -> bool:
        if self.split_max_bytes and self._split_bytes >= self.split_max_bytes:
            return True
        start = self._split_start_ns
        return bool(self.split_max_duration_ns and start is not None and timestamp_ns - start >= self.split_max_duration_ns)

    def flush(self) -> None:
        """Write the open MCAP chunk to the file and the file to the OS, so that a SIGKILL loses only what came
        after (rosbags closes a chunk only at 1 MiB). Reaches into rosbags' MCAP writer (pinned version):
        ``chunk``, ``close_chunk`` and ``bio`` of its storage."""
        storage = getattr(self._writer, "storage", None) if self._writer is not None else None
        if storage is None or not hasattr(storage, "close_chunk"):
            return
        if storage.chunk.bio.tell():
            storage.close_chunk()
        storage.bio.flush()

    def _finish(self, writer: Writer) -> None:
        """Close the open bag (``writer``); its metadata.yaml names the distribution as rosbag2 does (rosbags writes its own name)."""
        writer.close()
        metadata = self.paths[-1] / "metadata.yaml"
        metadata.write_text(metadata.read_text().replace("ros_distro: rosbags", f"ros_distro: {ROS_DISTRO}"))

    def close(self) -> None:
        if self._writer is not None:
            self._finish(self._writer)
            self._writer = None
