"""hybrid-bag replan: feed a recorded race into fresh irp_inference, opponent_prediction and sampling_planner
nodes and compare their trajectories with the recorded ones.

The recorded /track, and for every recorded ego state its /clock, /opponents and /ego/state, are published
in lockstep to the nodes (real rclpy nodes on one executor, sim time): for each state the driver waits for
the planner's answer stamped with it before publishing the next (for a race whose planner planned only the
replanning instants, ``plan_period_s``, the IRP node's StrategyParams between them, as the simulator did). Same code, same model and same
parameters give the same trajectories; the report says by how much they differ.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from hybrid_planner_ros.bag.reading import BagError, read_messages

TRAJECTORY_TOPIC = "/ego/trajectory"


def recorded_inputs(bag: Path) -> dict:
    """The bag's raw messages needed for replanning, grouped: track, ego states and opponents by stamp."""
    track, states, opponents, trajectories = None, [], {}, {}
    from hybrid_planner_ros.bag.reading import deserialize

    for topic, msgtype, _, raw in read_messages(bag):
        if topic == "/track" and track is None:
            track = raw
        elif topic == "/ego/state":
            msg = deserialize(raw, msgtype)
            states.append((msg.header.stamp.sec, msg.header.stamp.nanosec, raw))
        elif topic == "/opponents":
            msg = deserialize(raw, msgtype)
            opponents[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = raw
        elif topic == TRAJECTORY_TOPIC:
            msg = deserialize(raw, msgtype)
            trajectories[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = msg
    if track is None or not states:
        raise BagError(f"{bag}: needs /track and /ego/state to replan (recorded by hybrid-race)")
    return {"track": track, "states": states, "opponents": opponents, "trajectories": trajectories}


def replan_bag(bag: str | Path, planner_params: dict, irp_params: dict, tolerance_m: float = 1e-6, timeout_s: float = 5.0) -> dict:
    """Replan every recorded ego state; returns counts and the largest differences to the recorded plans."""
    import rclpy
    from hybrid_planner_msgs.msg import StrategyParams, Trajectory, Track, VehicleState, VehicleStateArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock

    from hybrid_planner_ros.nodes.common import LATCHED_QOS, LATEST_QOS, on_grid
    from hybrid_planner_ros.nodes.irp_inference import IRPInference
    from hybrid_planner_ros.nodes.opponent_prediction import OpponentPredictionNode
    from hybrid_planner_ros.nodes.sampling_planner import SamplingPlannerNode

    bag = Path(bag)
    data = recorded_inputs(bag)
    # The nodes here run in this process and must plan at once: a race's recorded parameters say autostart
    # false (its simulator drove their lifecycle), which here would leave them unconfigured.
    sim_time = {"use_sim_time": True, "autostart": True}
    rclpy.init()
    try:
        executor = SingleThreadedExecutor()
        to_params = lambda d: [Parameter(k, value=v) for k, v in d.items()]  # noqa: E731
        nodes: list[OpponentPredictionNode | IRPInference | SamplingPlannerNode] = [
            OpponentPredictionNode(parameter_overrides=to_params(sim_time)),
            IRPInference(parameter_overrides=to_params({"sync_state": True, **irp_params, **sim_time})),
            SamplingPlannerNode(
                parameter_overrides=to_params({"wait_for_predictions_s": timeout_s, **planner_params, **sim_time}),
                cli_args=["--ros-args", "-r", f"trajectory:={TRAJECTORY_TOPIC}", "-r", "trajectory_path:=/ego/trajectory_path"],
            ),
        ]
        driver = Node("replan_driver")
        clock_pub = driver.create_publisher(Clock, "/clock", QoSProfile(depth=10))
        track_pub = driver.create_publisher(Track, "/track", LATCHED_QOS)
        state_pub = driver.create_publisher(VehicleState, "/ego/state", LATEST_QOS)
        opp_pub = driver.create_publisher(VehicleStateArray, "/opponents", LATEST_QOS)
        answers: dict[tuple[int, int], Trajectory] = {}
        strategies: set[tuple[int, int]] = set()

        def on_trajectory(m: Trajectory) -> None:
            answers[(m.header.stamp.sec, m.header.stamp.nanosec)] = m

        driver.create_subscription(Trajectory, TRAJECTORY_TOPIC, on_trajectory, LATEST_QOS)
        # A race whose planner planned the replanning instants only (plan_period_s) stepped on the IRP node's answer
        # between them, as the simulator did (its wait_between_replans): the IRP node sees every state here too.
        period = float(planner_params.get("plan_period_s", 0.0))

        def on_strategy(m: StrategyParams) -> None:
            strategies.add((m.header.stamp.sec, m.header.stamp.nanosec))

        driver.create_subscription(StrategyParams, "/strategy", on_strategy, LATEST_QOS)
        for node in nodes + [driver]:
            executor.add_node(node)
        track_pub.publish(data["track"])
        deadline = time.monotonic() + 10.0
        while any(node.reference is None for node in nodes) and time.monotonic() < deadline:  # every node has the track
            executor.spin_once(timeout_sec=0.05)
        compared, missing, worst_xy, worst_v, over = 0, 0, 0.0, 0.0, 0
        for sec, nanosec, raw in data["states"]:
            key = (sec, nanosec)
            clock_pub.publish(Clock(clock=deserialize_message(raw, VehicleState).header.stamp))
            if key in data["opponents"]:
                opp_pub.publish(data["opponents"][key])
            state_pub.publish(raw)
            deadline = time.monotonic() + timeout_s
            if period > 0.0 and not on_grid(sec + 1e-9 * nanosec, 1.0 / period):
                while key not in strategies and time.monotonic() < deadline:
                    executor.spin_once(timeout_sec=0.01)
                continue  # no plan for this state, in the race or here
            while key not in answers and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.01)
            recorded = data["trajectories"].get(key)
            if key not in answers or recorded is None:
                missing += 1
                continue
            new = answers[key]
            xy = max((np.hypot(a.x - b.x, a.y - b.y) for a, b in zip(new.points, recorded.points)), default=np.inf)
            dv = max((abs(a.v - b.v) for a, b in zip(new.points, recorded.points)), default=np.inf)
            if len(new.points) != len(recorded.points):
                xy = dv = np.inf
            worst_xy, worst_v = max(worst_xy, float(xy)), max(worst_v, float(dv))
            over += int(xy > tolerance_m)
            compared += 1
        executor.shutdown()
        for node in nodes + [driver]:
            node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return {
        "bag": str(bag),
        "states": len(data["states"]),
        "planned_states": compared + missing,
        "compared": compared,
        "missing": missing,
        "max_position_diff_m": worst_xy,
        "max_speed_diff_mps": worst_v,
        "tolerance_m": tolerance_m,
        "over_tolerance": over,
        "identical_within_tolerance": compared > 0 and over == 0 and missing == 0,
    }


def race_settings(bag: Path, settings: str | None, model: str | None) -> tuple[dict, dict]:
    """The planner and IRP node parameters the race ran with: hybrid-race's summary.json next to the bag
    (a run folder), else ``<bag>.summary.json`` beside it (the committed examples)."""
    if settings:
        file = Path(settings)
    else:
        beside = bag.parent / "summary.json"
        file = beside if beside.is_file() else bag.with_name(bag.name + ".summary.json")
    if not file.is_file():
        raise BagError(f"{file}: no race settings; pass --settings SUMMARY.json of the race")
    nodes = json.loads(file.read_text()).get("race", {}).get("nodes")
    if not nodes:
        raise BagError(f"{file}: has no node settings (written by an older hybrid-race?)")
    planner = {k: v for k, v in nodes["sampling_planner"].items() if k != "use_sim_time"}
    irp = {k: v for k, v in nodes["irp_inference"].items() if k not in ("use_sim_time", "sync_state")}
    if model:
        irp.update({"model_file": model, "raceline_only": False})
    elif irp.get("model_file") and not Path(irp["model_file"]).is_file():
        from hybrid_planner_ros.paths import default_model_path

        # a race recorded on another machine or checkout: its absolute model path is not here
        print(f"hybrid-bag: the race's model {irp['model_file']} is not here; using {default_model_path()} (pass --model to choose)", file=sys.stderr)
        irp["model_file"] = str(default_model_path())
    return planner, irp
