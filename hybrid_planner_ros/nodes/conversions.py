"""The one place where messages become core types and back. No graph needed: unit-tested directly."""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from hybrid_planner_msgs.msg import Track
from nav_msgs.msg import Path
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from hybrid_planner_ros.track import Reference


def yaw_to_quaternion(yaw_rad: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw_rad), w=math.cos(0.5 * yaw_rad))


def quaternion_to_yaw(q: Quaternion) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def reference_to_track_msg(ref: Reference, frame_id: str, stamp: Time) -> Track:
    return Track(
        header=Header(frame_id=frame_id, stamp=stamp),
        name=ref.name,
        length=float(ref.length_m),
        s=ref.s_m.tolist(),
        x=ref.x_m.tolist(),
        y=ref.y_m.tolist(),
        yaw=ref.yaw_rad.tolist(),
        kappa=ref.kappa_1pm.tolist(),
        w_left=ref.w_left_m.tolist(),
        w_right=ref.w_right_m.tolist(),
        v_ref=ref.v_ref_mps.tolist(),
    )


def track_msg_to_reference(msg: Track) -> Reference:
    """Raises ValueError when the message is not a valid uniformly sampled reference."""
    arrays = {name: np.asarray(getattr(msg, name), dtype=np.float64) for name in ("s", "x", "y", "yaw", "kappa", "w_left", "w_right", "v_ref")}
    return Reference(
        name=msg.name, s_m=arrays["s"], x_m=arrays["x"], y_m=arrays["y"], yaw_rad=arrays["yaw"], kappa_1pm=arrays["kappa"],
        w_left_m=arrays["w_left"], w_right_m=arrays["w_right"], v_ref_mps=arrays["v_ref"], length_m=float(msg.length),
    )


def xy_to_path(x_m: np.ndarray, y_m: np.ndarray, yaw_rad: np.ndarray, frame_id: str, stamp: Time) -> Path:
    header = Header(frame_id=frame_id, stamp=stamp)
    poses = [
        PoseStamped(header=header, pose=Pose(position=Point(x=float(x), y=float(y), z=0.0), orientation=yaw_to_quaternion(float(yaw))))
        for x, y, yaw in zip(x_m, y_m, yaw_rad)
    ]
    return Path(header=header, poses=poses)


def reference_to_path(ref: Reference, frame_id: str, stamp: Time) -> Path:
    """The closed race line as a Path (first pose repeated at the end so RViz draws the loop closed)."""
    idx = np.append(np.arange(ref.n), 0)
    return xy_to_path(ref.x_m[idx], ref.y_m[idx], ref.yaw_rad[idx], frame_id, stamp)


def bounds_to_markers(ref: Reference, frame_id: str, stamp: Time) -> MarkerArray:
    """Left and right track edges as two closed LINE_STRIP markers (namespace 'track_bounds', ids 0 and 1)."""
    header = Header(frame_id=frame_id, stamp=stamp)
    markers = []
    for marker_id, offsets in enumerate((ref.w_left_m, -ref.w_right_m)):
        x, y = ref.to_cartesian(ref.s_m, offsets)
        idx = np.append(np.arange(ref.n), 0)
        markers.append(
            Marker(
                header=header, ns="track_bounds", id=marker_id, type=Marker.LINE_STRIP, action=Marker.ADD,
                pose=Pose(orientation=Quaternion(w=1.0)), color=ColorRGBA(r=0.9, g=0.9, b=0.9, a=1.0),
                points=[Point(x=float(px), y=float(py), z=0.0) for px, py in zip(x[idx], y[idx])],
            )
        )
        markers[-1].scale.x = 0.3
    return MarkerArray(markers=markers)
