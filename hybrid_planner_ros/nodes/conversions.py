"""The one place where messages become core types and back. No graph needed: unit-tested directly."""

from __future__ import annotations

from dataclasses import replace

import math
from typing import TYPE_CHECKING

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, TransformStamped
from hybrid_planner_msgs.msg import Prediction, PredictionArray, Track, Trajectory, TrajectoryPoint, VehicleState, VehicleStateArray
from nav_msgs.msg import Odometry, Path
from rclpy.serialization import deserialize_message
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from hybrid_planner_ros.angles import wrap_angle
from hybrid_planner_ros.frames import FrameTree
from hybrid_planner_ros.game.irp import AgentState
from hybrid_planner_ros.nodes.cdr import (
    TRAJECTORY_COUNT_FIELDS,
    CarState,
    TRAJECTORY_POINT_FIELDS,
    PathPoints,
    TrajectoryFields,
    path_cdr,
    path_points_from_cdr,
    trajectory_cdr,
    trajectory_from_cdr,
)
from hybrid_planner_ros.planning.ego_state import frenet_state_from_pose
from hybrid_planner_ros.planning.types import IRP, CheckCounts, FrenetState, PlanResult, Predictions
from hybrid_planner_ros.track import Reference

if TYPE_CHECKING:  # the prediction module compiles numba kernels: not for every node that converts messages
    from hybrid_planner_ros.prediction import OpponentPrediction


def stamp_to_s(stamp: Time) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def s_to_stamp(t_s: float) -> Time:
    sec = math.floor(t_s)
    return Time(sec=int(sec), nanosec=min(int(round((t_s - sec) * 1e9)), 999_999_999))


class WrongFrameError(ValueError):
    """A pose in another frame than the track's: taking it as the track's would plan from the wrong place."""


def pose_from_odometry(msg: Odometry, frame_id: str, frames: FrameTree | None = None) -> dict:
    """Stamp [s], x, y [m], yaw [rad], speed [m/s] (twist is in the body frame: forward + sideways).

    The pose must be in ``frame_id`` (the track's frame) or in a frame that ``frames`` (the /tf tree)
    connects to it; then it is transformed with the newest transform (not interpolated at the stamp). Any
    other header.frame_id, the empty one included, raises WrongFrameError.
    """
    if msg.header.frame_id != frame_id:
        transform = frames.lookup(frame_id, msg.header.frame_id) if frames is not None and msg.header.frame_id else None
        if transform is None:
            raise WrongFrameError(
                f"odometry pose is in frame {msg.header.frame_id!r}, the track is in {frame_id!r}: not planned "
                f"(no transform {msg.header.frame_id!r} -> {frame_id!r} on /tf; publish "
                f"{msg.child_frame_id or 'the ego'} in {frame_id!r} or that transform)"
            )
        p, q, v = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist.linear
        x, y, yaw = transform.apply_pose(p.x, p.y, quaternion_to_yaw(q))
        return {
            "t_s": stamp_to_s(msg.header.stamp),
            "x_m": x,
            "y_m": y,
            "yaw_rad": yaw,
            "v_mps": math.hypot(v.x, v.y),
            "a_mps2": 0.0,
            "s_hint_m": None,
            "frenet": None,
        }
    p, q, v = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist.linear
    return {
        "t_s": stamp_to_s(msg.header.stamp),
        "x_m": p.x,
        "y_m": p.y,
        "yaw_rad": quaternion_to_yaw(q),
        "v_mps": math.hypot(v.x, v.y),
        "a_mps2": 0.0,
        "s_hint_m": None,
        "frenet": None,
    }


def pose_from_vehicle_state(msg: VehicleState) -> dict:
    """Like pose_from_odometry, plus the acceleration, the state's own s as a projection hint, and with
    ``frenet_valid`` its exact Frenet state under "frenet" (None when invalid or not finite)."""
    p = msg.pose.position
    hint = msg.s if math.isfinite(msg.s) and msg.s != 0.0 else None
    frenet = None
    if msg.frenet_valid:
        try:
            frenet = FrenetState(msg.s, max(msg.s_dot, 0.0), msg.s_ddot, msg.d, msg.d_dot, msg.d_ddot)
        except ValueError:
            frenet = None
    return {
        "t_s": stamp_to_s(msg.header.stamp),
        "x_m": p.x,
        "y_m": p.y,
        "yaw_rad": quaternion_to_yaw(msg.pose.orientation),
        "v_mps": msg.v,
        "a_mps2": msg.a,
        "s_hint_m": hint,
        "frenet": frenet,
    }


# What a racing car's state can be. Beyond these a message is a fault, not a car: it is refused (ValueError)
# like a non-finite one, before any of it reaches the planner or the game step.
MAX_SPEED_MPS = 150.0  # |v|, |s_dot|, |d_dot|
MAX_ACCELERATION_MPS2 = 200.0  # |a|, |s_ddot|, |d_ddot|
MAX_OFFSET_M = 100.0  # |d| from the race line: farther, the car is not on this track


def frenet_from_pose(pose: dict, ref: Reference) -> FrenetState:
    """The exact Frenet state a pose dict carries (s wrapped onto the lap), else its projection onto ``ref``;
    ValueError if not finite or out of the ranges above."""
    for name, limit in (("v_mps", MAX_SPEED_MPS), ("a_mps2", MAX_ACCELERATION_MPS2)):
        if not abs(pose[name]) <= limit:
            raise ValueError(f"{name} = {pose[name]!r} is not a car's (|{name}| <= {limit:g})")
    frenet = pose["frenet"]
    if frenet is not None:
        if not abs(frenet.s_m) <= 10.0 * ref.length_m:
            raise ValueError(f"s = {frenet.s_m!r} m is not on a lap of {ref.length_m:.0f} m")
        frenet = replace(frenet, s_m=float(np.mod(frenet.s_m, ref.length_m)))
    else:
        # A point far off the map would send the projection's Newton steps to infinity: refuse it first.
        for name, value, samples in (("x", pose["x_m"], ref.x_m), ("y", pose["y_m"], ref.y_m)):
            if not float(samples.min()) - MAX_OFFSET_M <= value <= float(samples.max()) + MAX_OFFSET_M:
                raise ValueError(f"{name} = {value!r} m is not on this track (more than {MAX_OFFSET_M:g} m outside its map)")
        frenet = frenet_state_from_pose(ref, pose["x_m"], pose["y_m"], pose["yaw_rad"], pose["v_mps"], pose["a_mps2"], pose["s_hint_m"])
    checks = (
        ("d", frenet.d_m, MAX_OFFSET_M),
        ("s_dot", frenet.s_dot_mps, MAX_SPEED_MPS),
        ("d_dot", frenet.d_dot_mps, MAX_SPEED_MPS),
        ("s_ddot", frenet.s_ddot_mps2, MAX_ACCELERATION_MPS2),
        ("d_ddot", frenet.d_ddot_mps2, MAX_ACCELERATION_MPS2),
    )
    for name, value, limit in checks:
        if not abs(value) <= limit:
            raise ValueError(f"{name} = {value!r} is not a car's on this track (|{name}| <= {limit:g})")
    return frenet


def agent_state_from_pose(pose: dict, ref: Reference) -> AgentState:
    """The game's AgentState of a car (s, d, v >= 0, heading error to the race line), exactly as the
    simulator's ``observation_agents`` builds it; ValueError for a non-finite state."""
    frenet = frenet_from_pose(pose, ref)
    if not math.isfinite(pose["v_mps"]):
        raise ValueError(f"speed must be finite, got {pose['v_mps']}")
    heading_err = wrap_angle(pose["yaw_rad"] - float(ref.heading(np.array([frenet.s_m]))[0]))
    return AgentState(s_m=frenet.s_m, d_m=frenet.d_m, v_mps=max(float(pose["v_mps"]), 0.0), heading_err_rad=float(heading_err))


def agent_states_from_msg(msg: VehicleStateArray, ref: Reference) -> tuple[list[AgentState], list[str]]:
    """The AgentStates of every usable car of a VehicleStateArray, and the ids of those skipped (not finite)."""
    agents, skipped = [], []
    for state in msg.states:
        try:
            agents.append(agent_state_from_pose(pose_from_vehicle_state(state), ref))
        except ValueError:
            skipped.append(state.id)
    return agents, skipped


def states_to_frenet(msg: VehicleStateArray, ref: Reference) -> tuple[list[str], list[FrenetState], list[str]]:
    """(ids, Frenet states) of every usable car of a VehicleStateArray, and the ids that were skipped."""
    ids, states, skipped = [], [], []
    for state in msg.states:
        try:
            states.append(frenet_from_pose(pose_from_vehicle_state(state), ref))
            ids.append(state.id)
        except ValueError:
            skipped.append(state.id)
    return ids, states, skipped


def path_points(msg: Path) -> PathPoints:
    """A Path message's stamp, frame and poses as arrays (what cdr.path_points_from_cdr reads from bytes)."""
    x = np.array([p.pose.position.x for p in msg.poses])
    y = np.array([p.pose.position.y for p in msg.poses])
    yaw = np.array([quaternion_to_yaw(p.pose.orientation) for p in msg.poses])
    return PathPoints(msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id, x, y, yaw)


def path_points_from_bytes(data: bytes) -> PathPoints:
    """A raw subscription's Path bytes as PathPoints: the array reader, or rclpy's deserialiser for a Path whose
    poses carry headers of different lengths. Raises ValueError for bytes that are not a Path."""
    points = path_points_from_cdr(data)
    if points is None:
        points = path_points(deserialize_message(data, Path))
    return points


def path_to_irp(msg: Path | PathPoints, ref: Reference) -> IRP:
    """IRP d(s) from a Path of poses along the race line (each projected with the previous s as hint).

    s is unwrapped across the start/finish line; poses that do not advance s are dropped. Raises
    ValueError for fewer than two usable poses.
    """
    points = msg if isinstance(msg, PathPoints) else path_points(msg)
    if points.x_m.size < 2:
        raise ValueError(f"IRP path needs at least 2 poses, got {points.x_m.size}")
    x, y = points.x_m, points.y_m
    s0, _ = ref.to_frenet(x[:1], y[:1])
    # Consecutive poses are close: the first pose's s, advanced by the path length so far, is a good hint.
    hint = s0[0] + np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    s, d = ref.to_frenet(x, y, s_hint_m=hint)
    s = np.unwrap(s, period=ref.length_m)
    keep = np.concatenate([[True], np.diff(s) > 1e-6])
    keep &= s >= np.maximum.accumulate(s)
    return IRP(s_m=s[keep], d_m=d[keep])


def predictions_from_msg(msg: PredictionArray, ego_time_s: float) -> Predictions:
    """Predictions with times relative to the ego state's time. Rows are resampled to a common length."""
    rows = [p for p in msg.predictions if len(p.t) >= 2 and len(p.t) == len(p.s) == len(p.d)]
    if not rows:
        return Predictions.empty()
    n = min(len(p.t) for p in rows)
    offset = stamp_to_s(msg.header.stamp) - ego_time_s
    t = np.array([np.asarray(p.t[:n]) for p in rows]) + offset
    s = np.array([np.asarray(p.s[:n]) for p in rows])
    d = np.array([np.asarray(p.d[:n]) for p in rows])
    return Predictions(t_s=t, s_m=s, d_m=d)


def plan_to_trajectory_msg(result: PlanResult, agent_id: str, frame_id: str, stamp: Time, planning_time_ms: float) -> Trajectory:
    counts = result.counts
    columns = zip(
        result.t_s,
        result.s_m,
        result.d_m,
        result.x_m,
        result.y_m,
        result.yaw_rad,
        result.kappa_1pm,
        result.v_mps,
        result.ax_mps2,
        result.s_dot_mps,
        result.s_ddot_mps2,
        result.d_dot_mps,
        result.d_ddot_mps2,
    )
    points = [
        TrajectoryPoint(
            t=float(t),
            s=float(s),
            d=float(d),
            x=float(x),
            y=float(y),
            yaw=float(yaw),
            kappa=float(k),
            v=float(v),
            a=float(a),
            s_dot=float(sd),
            s_ddot=float(sdd),
            d_dot=float(dd),
            d_ddot=float(ddd),
        )
        for t, s, d, x, y, yaw, k, v, a, sd, sdd, dd, ddd in columns
    ]
    return Trajectory(
        header=Header(frame_id=frame_id, stamp=stamp),
        agent_id=agent_id,
        points=points,
        cost=float(result.cost),
        strategy_cost=float(result.strategy_cost),
        n_candidates=counts.total,
        n_feasible=counts.feasible,
        n_removed_curvature=counts.removed_curvature,
        n_removed_bounds=counts.removed_bounds,
        n_removed_acceleration=counts.removed_acceleration,
        fallback=bool(result.fallback),
        planning_time_ms=float(planning_time_ms),
    )


def plan_to_path(result: PlanResult, frame_id: str, stamp: Time) -> Path:
    return xy_to_path(result.x_m, result.y_m, result.yaw_rad, frame_id, stamp)


def plan_to_trajectory_bytes(result: PlanResult, agent_id: str, frame_id: str, stamp: Time, planning_time_ms: float) -> bytes:
    """plan_to_trajectory_msg's message as CDR bytes, for a raw publish (cdr module doc)."""
    columns = {
        "t": result.t_s,
        "s": result.s_m,
        "d": result.d_m,
        "x": result.x_m,
        "y": result.y_m,
        "yaw": result.yaw_rad,
        "kappa": result.kappa_1pm,
        "v": result.v_mps,
        "a": result.ax_mps2,
        "s_dot": result.s_dot_mps,
        "s_ddot": result.s_ddot_mps2,
        "d_dot": result.d_dot_mps,
        "d_ddot": result.d_ddot_mps2,
    }
    points = np.stack([np.asarray(columns[name], dtype=np.float64) for name in TRAJECTORY_POINT_FIELDS], axis=1)
    c = result.counts
    counts = (int(c.total), int(c.feasible), int(c.removed_curvature), int(c.removed_bounds), int(c.removed_acceleration))
    fields = TrajectoryFields(
        stamp.sec,
        stamp.nanosec,
        frame_id,
        agent_id,
        points,
        float(result.cost),
        float(result.strategy_cost),
        counts,
        bool(result.fallback),
        float(planning_time_ms),
    )
    return trajectory_cdr(fields)


def plan_to_path_bytes(result: PlanResult, frame_id: str, stamp: Time) -> bytes:
    """plan_to_path's message as CDR bytes, for a raw publish (cdr module doc: a fraction of the cost)."""
    return path_cdr(result.x_m, result.y_m, result.yaw_rad, frame_id, stamp.sec, stamp.nanosec)


def base_link_transform(agent_id: str, frame_id: str, stamp: Time, x: float, y: float, yaw: float) -> TransformStamped:
    """frame_id -> <agent_id>/base_link: a car's centre and heading (z = 0), as /tf carries it."""
    transform = TransformStamped(header=Header(frame_id=frame_id, stamp=stamp), child_frame_id=f"{agent_id}/base_link")
    transform.transform.translation.x, transform.transform.translation.y = float(x), float(y)
    transform.transform.rotation = yaw_to_quaternion(float(yaw))
    return transform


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
    ref = Reference(
        name=msg.name,
        s_m=arrays["s"],
        x_m=arrays["x"],
        y_m=arrays["y"],
        yaw_rad=arrays["yaw"],
        kappa_1pm=arrays["kappa"],
        w_left_m=arrays["w_left"],
        w_right_m=arrays["w_right"],
        v_ref_mps=arrays["v_ref"],
        length_m=float(msg.length),
    )
    # The projection's lookup grid takes seconds on a long track: build it now, not in the first planning cycle.
    ref.to_frenet(ref.x_m[:1], ref.y_m[:1])
    return ref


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
                header=header,
                ns="track_bounds",
                id=marker_id,
                type=Marker.LINE_STRIP,
                action=Marker.ADD,
                pose=Pose(orientation=Quaternion(w=1.0)),
                color=ColorRGBA(r=0.9, g=0.9, b=0.9, a=1.0),
                points=[Point(x=float(px), y=float(py), z=0.0) for px, py in zip(x[idx], y[idx])],
            )
        )
        markers[-1].scale.x = 0.3
    return MarkerArray(markers=markers)


def prediction_to_msg(prediction: OpponentPrediction, ids: list[str], frame_id: str, stamp: Time) -> PredictionArray:
    """PredictionArray with one Prediction per row of ``prediction`` (times relative to ``stamp``)."""
    dt = float(prediction.t_s[1] - prediction.t_s[0]) if prediction.t_s.size > 1 else 0.0
    t = prediction.t_s.tolist()
    return PredictionArray(
        header=Header(frame_id=frame_id, stamp=stamp),
        predictions=[
            Prediction(
                id=ids[i],
                dt=dt,
                t=t,
                s=prediction.s_m[i].tolist(),
                d=prediction.d_m[i].tolist(),
                x=prediction.x_m[i].tolist(),
                y=prediction.y_m[i].tolist(),
                v=prediction.v_mps[i].tolist(),
            )
            for i in range(prediction.n_opponents)
        ],
    )


def trajectory_msg_to_plan(msg: Trajectory) -> PlanResult:
    """The PlanResult a Trajectory message was made from (lateral acceleration from v^2 kappa).

    Raises ValueError for fewer than two points or non-finite values.
    """
    points = np.array([[getattr(p, name) for name in TRAJECTORY_POINT_FIELDS] for p in msg.points], dtype=np.float64)
    counts = tuple(int(getattr(msg, name)) for name in TRAJECTORY_COUNT_FIELDS)
    return _plan_of(points.reshape(-1, len(TRAJECTORY_POINT_FIELDS)), counts, float(msg.cost), float(msg.strategy_cost), bool(msg.fallback))


def header_stamp_s(data: bytes) -> float:
    """The header stamp [s] of CDR bytes of a message that starts with a std_msgs/Header (a Trajectory, a Path),
    without reading the rest; NaN (matching no time) for bytes too short to hold one."""
    if len(data) < 12:
        return math.nan
    sec, nanosec = np.frombuffer(data, "<u4", count=2, offset=4)
    return int(sec.astype("<i4")) + 1e-9 * int(nanosec)


def trajectory_bytes_to_plan(data: bytes) -> tuple[float, PlanResult]:
    """(stamp [s], PlanResult) of Trajectory CDR bytes, as trajectory_msg_to_plan of the message they hold;
    for a raw subscription (cdr module doc). Raises ValueError as it does, and for bytes that are no Trajectory."""
    fields = trajectory_from_cdr(data)
    plan = _plan_of(fields.points, fields.counts, fields.cost, fields.strategy_cost, fields.fallback)
    return fields.sec + 1e-9 * fields.nanosec, plan


def _plan_of(points: np.ndarray, counts: tuple[int, ...], cost: float, strategy_cost: float, fallback: bool) -> PlanResult:
    """A PlanResult of a Trajectory's points (n, 13), in TRAJECTORY_POINT_FIELDS order, and its other fields."""
    if points.shape[0] < 2:
        raise ValueError(f"trajectory needs at least 2 points, got {points.shape[0]}")
    if not np.all(np.isfinite(points)):
        raise ValueError("trajectory has non-finite values")
    cols = {name: points[:, k].copy() for k, name in enumerate(TRAJECTORY_POINT_FIELDS)}
    total, feasible, curvature, bounds, acceleration = counts
    return PlanResult(
        t_s=cols["t"],
        s_m=cols["s"],
        s_dot_mps=cols["s_dot"],
        s_ddot_mps2=cols["s_ddot"],
        d_m=cols["d"],
        d_dot_mps=cols["d_dot"],
        d_ddot_mps2=cols["d_ddot"],
        x_m=cols["x"],
        y_m=cols["y"],
        yaw_rad=cols["yaw"],
        kappa_1pm=cols["kappa"],
        v_mps=cols["v"],
        ax_mps2=cols["a"],
        ay_mps2=cols["v"] ** 2 * cols["kappa"],
        cost=cost,
        strategy_cost=strategy_cost,
        counts=CheckCounts(total, curvature, bounds, acceleration, feasible),
        fallback=fallback,
        braking=False,
        index=-1,
    )


def vehicle_state_msg(
    agent_id: str, frame_id: str, stamp: Time, x: float, y: float, yaw: float, v: float, a: float, frenet: FrenetState
) -> VehicleState:
    """A VehicleState with the exact Frenet state (frenet_valid = True)."""
    return VehicleState(
        header=Header(frame_id=frame_id, stamp=stamp),
        id=agent_id,
        pose=Pose(position=Point(x=float(x), y=float(y), z=0.0), orientation=yaw_to_quaternion(float(yaw))),
        v=float(v),
        a=float(a),
        s=frenet.s_m,
        d=frenet.d_m,
        s_dot=frenet.s_dot_mps,
        s_ddot=frenet.s_ddot_mps2,
        d_dot=frenet.d_dot_mps,
        d_ddot=frenet.d_ddot_mps2,
        frenet_valid=True,
    )


def car_state(agent_id: str, x: float, y: float, yaw: float, v: float, a: float, frenet: FrenetState) -> CarState:
    """vehicle_state_msg's values, for the CDR writers (cdr.vehicle_state_cdr, cdr.vehicle_state_array_cdr)."""
    pose = (float(x), float(y), float(yaw), float(v), float(a))
    return CarState(agent_id, *pose, frenet.s_m, frenet.d_m, frenet.s_dot_mps, frenet.s_ddot_mps2, frenet.d_dot_mps, frenet.d_ddot_mps2)


def odometry_msg(agent_id: str, frame_id: str, stamp: Time, x: float, y: float, yaw: float, v: float) -> Odometry:
    msg = Odometry(header=Header(frame_id=frame_id, stamp=stamp), child_frame_id=agent_id)
    msg.pose.pose = Pose(position=Point(x=float(x), y=float(y), z=0.0), orientation=yaw_to_quaternion(float(yaw)))
    msg.twist.twist.linear.x = float(v)
    return msg
