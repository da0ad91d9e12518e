"""nav_msgs/Path as CDR bytes, written and read with numpy instead of one Python object per pose.

A Path of n poses is 4 n + 3 message objects in rclpy (PoseStamped, Header, Pose, Point, Quaternion per
pose), and building or taking one took milliseconds per IRP in the graph (docs/benchmarks.md, "graph"). The
bytes here are what rclpy's serialisation writes (test/test_msgs_and_conversions.py compares them byte for
byte), so a raw publisher and a raw subscription interoperate with every other Path publisher and
subscriber and with the bags.

Layout (XCDR1, little endian, offsets from the end of the 4-byte encapsulation header, each field aligned
to its size): header (int32 sec, uint32 nanosec, string frame_id as uint32 length incl. NUL + bytes), then
uint32 n, then n PoseStamped records: header as above, 3 + 4 float64 (position, orientation) aligned to 8.
Every record but the first starts 8-aligned, so with one frame_id for all poses records 2..n have one
layout and are written and read as rows of one array.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from builtin_interfaces.msg import Time
from std_msgs.msg import Header

ENCAPSULATION = b"\x00\x01\x00\x00"  # plain CDR, little endian
_U32 = np.dtype("<u4")


class PathPoints(NamedTuple):
    """A Path's header stamp and frame and its poses as arrays (n,): x, y [m] and yaw [rad] (from the
    orientation, assumed a rotation about z)."""

    sec: int
    nanosec: int
    frame_id: str
    x_m: np.ndarray
    y_m: np.ndarray
    yaw_rad: np.ndarray

    @property
    def header(self) -> Header:
        return Header(frame_id=self.frame_id, stamp=Time(sec=self.sec, nanosec=self.nanosec))


def _string(text: bytes) -> bytes:
    return np.array([len(text) + 1], _U32).tobytes() + text + b"\x00"


def _pad(offset: int, alignment: int) -> int:
    return -offset % alignment


def _record_head(sec: int, nanosec: int, frame: bytes, start: int) -> tuple[bytes, int]:
    """The bytes of a pose record before its doubles, padding included, for a record starting at ``start``."""
    head = np.array([sec], "<i4").tobytes() + np.array([nanosec], _U32).tobytes() + _string(frame)
    return head + b"\x00" * _pad(start + len(head), 8), len(head) + _pad(start + len(head), 8)


def path_cdr(x_m: np.ndarray, y_m: np.ndarray, yaw_rad: np.ndarray, frame_id: str, sec: int, nanosec: int) -> bytes:
    """The CDR bytes of a Path with one pose per (x, y, yaw), z = 0, every header the path's."""
    frame = frame_id.encode()
    x, y, yaw = (np.asarray(v, dtype=np.float64).ravel() for v in (x_m, y_m, yaw_rad))
    if not x.size == y.size == yaw.size:
        raise ValueError(f"x, y and yaw must have one length, got {x.size}, {y.size}, {yaw.size}")
    n = x.size
    out = bytearray(np.array([sec], "<i4").tobytes() + np.array([nanosec], _U32).tobytes() + _string(frame))
    out += b"\x00" * _pad(len(out), 4) + np.array([n], _U32).tobytes()
    if n == 0:
        return ENCAPSULATION + bytes(out)
    values = np.zeros((n, 7))
    values[:, 0], values[:, 1] = x, y
    # math's sin and cos, as conversions.yaw_to_quaternion: numpy's may differ in the last bit.
    values[:, 5] = [math.sin(0.5 * v) for v in yaw.tolist()]
    values[:, 6] = [math.cos(0.5 * v) for v in yaw.tolist()]
    head, _ = _record_head(sec, nanosec, frame, len(out))
    out += head + values[0].tobytes()
    if n > 1:
        head, size = _record_head(sec, nanosec, frame, 0)  # the following records start 8-aligned
        rows = np.empty((n - 1, size + 56), np.uint8)
        rows[:, :size] = np.frombuffer(head, np.uint8)
        rows[:, size:] = values[1:].view(np.uint8).reshape(n - 1, 56)
        out += rows.tobytes()
    return ENCAPSULATION + bytes(out)


def path_points_from_cdr(data: bytes) -> PathPoints | None:
    """The PathPoints of Path CDR bytes; None when the poses' headers differ in length from the first one's
    (then the caller deserialises the message the slow way). Raises ValueError for bytes that are not a Path."""
    buffer = np.frombuffer(data, np.uint8)
    try:
        if bytes(data[:2]) != ENCAPSULATION[:2]:
            raise ValueError("not little-endian CDR")
        body = buffer[4:]
        sec, nanosec = int(body[0:4].view("<i4")[0]), int(body[4:8].view(_U32)[0])
        length = int(body[8:12].view(_U32)[0])
        frame = bytes(body[12 : 12 + length - 1]).decode()
        offset = 12 + length
        offset += _pad(offset, 4)
        n = int(body[offset : offset + 4].view(_U32)[0])
        offset += 4
        values = np.empty((n, 7))
        if n:
            first_length = int(body[offset + 8 : offset + 12].view(_U32)[0])
            start = offset + 12 + first_length
            start += _pad(start, 8)
            values[0] = body[start : start + 56].view("<f8")
            offset = start + 56
        if n > 1:
            size = 12 + first_length
            size += _pad(size, 8)
            rows = body[offset : offset + (n - 1) * (size + 56)]
            if rows.size != (n - 1) * (size + 56):
                return None
            rows = rows.reshape(n - 1, size + 56)
            if np.any(rows[:, 8:12].copy().view(_U32)[:, 0] != first_length):
                return None
            values[1:] = rows[:, size:].copy().view("<f8")
    except (IndexError, UnicodeDecodeError) as err:
        raise ValueError(f"not a nav_msgs/Path in CDR: {err}") from None
    qx, qy, qz, qw = values[:, 3], values[:, 4], values[:, 5], values[:, 6]
    yaw = np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return PathPoints(sec, nanosec, frame, values[:, 0].copy(), values[:, 1].copy(), yaw)
