"""nav_msgs/Path and hybrid_planner_msgs/Trajectory as CDR bytes, written and read with numpy instead of one
Python object per pose or point; the simulator's VehicleState(Array) and TFMessage written with struct.

A Path of n poses is 4 n + 3 message objects in rclpy (PoseStamped, Header, Pose, Point, Quaternion per
pose), and building or taking one took milliseconds per IRP in the graph (docs/benchmarks.md, "graph"). The
bytes here are laid out as rclpy's serialisation writes them (test/test_msgs_and_conversions.py: rclpy reads
ours as the same message and we read rclpy's, in every alignment case; the padding is zero here, while rclpy
leaves it unset), so a raw publisher and a raw subscription interoperate with every other publisher and
subscriber of the type and with the bags.

Layout (XCDR1, little endian, offsets from the end of the 4-byte encapsulation header, each field aligned
to its size): header (int32 sec, uint32 nanosec, string frame_id as uint32 length incl. NUL + bytes), then
uint32 n, then n PoseStamped records: header as above, 3 + 4 float64 (position, orientation) aligned to 8.
Every record but the first starts 8-aligned, so with one frame_id for all poses records 2..n have one
layout and are written and read as rows of one array. A Trajectory (the planner's answer, every step of a
graph race, 31 TrajectoryPoint objects in rclpy) is header, string agent_id, uint32 n, n points of 13 float64
after one 8-alignment, then float64 cost and strategy_cost, five uint32 counts, a bool and float64
planning_time_ms aligned to 8.
"""

from __future__ import annotations

import math
import struct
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


# -- hybrid_planner_msgs/Trajectory ------------------------------------------------------------------------
# The fields of one TrajectoryPoint, in the message's order: 13 float64, 104 bytes, so that after the first
# point's 8-alignment the points are rows of one (n, 13) array.
TRAJECTORY_POINT_FIELDS = ("t", "s", "d", "x", "y", "yaw", "kappa", "v", "a", "s_dot", "s_ddot", "d_dot", "d_ddot")
# The uint32 check counts after cost and strategy_cost, in the message's order.
TRAJECTORY_COUNT_FIELDS = ("n_candidates", "n_feasible", "n_removed_curvature", "n_removed_bounds", "n_removed_acceleration")


class TrajectoryFields(NamedTuple):
    """A Trajectory message's fields, its points as an (n, 13) array in TRAJECTORY_POINT_FIELDS order and its
    check counts as a tuple in TRAJECTORY_COUNT_FIELDS order."""

    sec: int
    nanosec: int
    frame_id: str
    agent_id: str
    points: np.ndarray
    cost: float
    strategy_cost: float
    counts: tuple[int, int, int, int, int]
    fallback: bool
    planning_time_ms: float


def trajectory_cdr(fields: TrajectoryFields) -> bytes:
    """The CDR bytes of a Trajectory (the layout of the module doc: header, agent_id, the points after an
    8-alignment, then the scalars, each aligned to its size), as rclpy writes them."""
    points = np.ascontiguousarray(fields.points, dtype="<f8")
    if points.ndim != 2 or points.shape[1] != len(TRAJECTORY_POINT_FIELDS):
        raise ValueError(f"points must be (n, {len(TRAJECTORY_POINT_FIELDS)}), got {points.shape}")
    out = bytearray(np.array([fields.sec], "<i4").tobytes() + np.array([fields.nanosec], _U32).tobytes() + _string(fields.frame_id.encode()))
    out += b"\x00" * _pad(len(out), 4) + _string(fields.agent_id.encode())
    out += b"\x00" * _pad(len(out), 4) + np.array([points.shape[0]], _U32).tobytes()
    out += b"\x00" * _pad(len(out), 8) + points.tobytes()
    out += b"\x00" * _pad(len(out), 8) + np.array([fields.cost, fields.strategy_cost], "<f8").tobytes()
    out += np.array(fields.counts, _U32).tobytes() + bytes([1 if fields.fallback else 0])
    out += b"\x00" * _pad(len(out), 8) + np.array([fields.planning_time_ms], "<f8").tobytes()
    return ENCAPSULATION + bytes(out)


def trajectory_from_cdr(data: bytes) -> TrajectoryFields:
    """The fields of Trajectory CDR bytes (trajectory_cdr's inverse, and rclpy's bytes read back). Raises
    ValueError for bytes that are not a Trajectory."""
    body = np.frombuffer(data, np.uint8)[4:]
    try:
        if bytes(data[:2]) != ENCAPSULATION[:2]:
            raise ValueError("not little-endian CDR")
        sec, nanosec = int(body[0:4].view("<i4")[0]), int(body[4:8].view(_U32)[0])
        offset = 8
        strings = []
        for _ in range(2):  # frame_id, agent_id
            offset += _pad(offset, 4)
            length = int(body[offset : offset + 4].view(_U32)[0])
            strings.append(bytes(body[offset + 4 : offset + 3 + length]).decode())
            offset += 4 + length
        offset += _pad(offset, 4)
        n = int(body[offset : offset + 4].view(_U32)[0])
        offset += 4
        offset += _pad(offset, 8)
        size = 8 * len(TRAJECTORY_POINT_FIELDS) * n
        points = body[offset : offset + size].copy().view("<f8").reshape(n, len(TRAJECTORY_POINT_FIELDS))
        offset += size
        offset += _pad(offset, 8)
        cost, strategy = body[offset : offset + 16].copy().view("<f8")
        counts = tuple(int(c) for c in body[offset + 16 : offset + 36].copy().view(_U32))
        fallback = bool(body[offset + 36])
        offset += 37
        offset += _pad(offset, 8)
        (planning_ms,) = body[offset : offset + 8].copy().view("<f8")
    except (IndexError, ValueError, UnicodeDecodeError) as err:
        raise ValueError(f"not a hybrid_planner_msgs/Trajectory in CDR: {err}") from None
    frame_id, agent_id = strings
    return TrajectoryFields(sec, nanosec, frame_id, agent_id, points, float(cost), float(strategy), counts, fallback, float(planning_ms))  # type: ignore[arg-type]


# -- hybrid_planner_msgs/VehicleState(Array), tf2_msgs/TFMessage: the simulator's messages of every step ---------
class _Writer:
    """An XCDR1 little-endian body written field by field, each aligned to its size from the body's start."""

    def __init__(self) -> None:
        self.out = bytearray()

    def _align(self, size: int) -> None:
        self.out += b"\x00" * _pad(len(self.out), size)

    def header(self, sec: int, nanosec: int, frame: bytes) -> None:
        self._align(4)
        self.out += struct.pack("<iI", sec, nanosec)
        self.string(frame)

    def string(self, text: bytes) -> None:
        self._align(4)
        self.out += struct.pack("<I", len(text) + 1) + text + b"\x00"

    def count(self, n: int) -> None:
        self._align(4)
        self.out += struct.pack("<I", n)

    def doubles(self, *values: float) -> None:
        self._align(8)
        self.out += struct.pack(f"<{len(values)}d", *values)

    def boolean(self, value: bool) -> None:
        self.out.append(1 if value else 0)

    def message(self) -> bytes:
        return ENCAPSULATION + bytes(self.out)


class CarState(NamedTuple):
    """What a VehicleState carries of one car (frenet_valid True, yaw_rate 0, as conversions.vehicle_state_msg
    writes it): id, map pose x, y [m], yaw [rad], v [m/s], a [m/s^2] and the Frenet state."""

    agent_id: str
    x_m: float
    y_m: float
    yaw_rad: float
    v_mps: float
    a_mps2: float
    s_m: float
    d_m: float
    s_dot_mps: float
    s_ddot_mps2: float
    d_dot_mps: float
    d_ddot_mps2: float


def _write_state(writer: _Writer, car: CarState, frame: bytes, sec: int, nanosec: int) -> None:
    writer.header(sec, nanosec, frame)
    writer.string(car.agent_id.encode())
    # Pose: position, then the orientation about z with math's sin and cos (conversions.yaw_to_quaternion).
    writer.doubles(car.x_m, car.y_m, 0.0, 0.0, 0.0, math.sin(0.5 * car.yaw_rad), math.cos(0.5 * car.yaw_rad))
    writer.doubles(car.v_mps, car.a_mps2, 0.0, car.s_m, car.d_m, car.s_dot_mps, car.s_ddot_mps2, car.d_dot_mps, car.d_ddot_mps2)
    writer.boolean(True)


def vehicle_state_cdr(car: CarState, frame_id: str, sec: int, nanosec: int) -> bytes:
    """The CDR bytes of the VehicleState of ``car`` stamped (sec, nanosec) in ``frame_id``."""
    writer = _Writer()
    _write_state(writer, car, frame_id.encode(), sec, nanosec)
    return writer.message()


def vehicle_state_array_cdr(cars: list[CarState], frame_id: str, sec: int, nanosec: int) -> bytes:
    """The CDR bytes of a VehicleStateArray of ``cars``, the array's header and every state's the same."""
    writer, frame = _Writer(), frame_id.encode()
    writer.header(sec, nanosec, frame)
    writer.count(len(cars))
    for car in cars:
        _write_state(writer, car, frame, sec, nanosec)
    return writer.message()


def transforms_cdr(poses: list[tuple[str, float, float, float]], frame_id: str, sec: int, nanosec: int) -> bytes:
    """The CDR bytes of a tf2_msgs/TFMessage with one transform frame_id -> child per (child, x, y, yaw), z = 0
    (conversions.base_link_transform's)."""
    writer, frame = _Writer(), frame_id.encode()
    writer.count(len(poses))
    for child, x, y, yaw in poses:
        writer.header(sec, nanosec, frame)
        writer.string(child.encode())
        writer.doubles(x, y, 0.0, 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))
    return writer.message()
