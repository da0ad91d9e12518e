"""opponent_prediction: predicts every opponent over the planning horizon (Frenet offset held; speed along the race-line profile by default,
or constant).

Inputs: track (latched Track), opponents (VehicleStateArray, e.g. from the simulator or a perception
stack: only pose, speed and stamp are needed; s is used as a projection hint when non-zero). Output:
predictions (PredictionArray, stamped with the opponents' stamp), published for each new opponent array.
Settings: config/opponent_prediction.yaml (``prediction.*``, the simulator's too); live changes apply from
the next opponent message.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np
from hybrid_planner_msgs.msg import PredictionArray, Track, VehicleStateArray

from hybrid_planner_ros.nodes.common import LATCHED_QOS, LATEST_QOS, NodeSettings, run_node
from hybrid_planner_ros.nodes.health import Health
from hybrid_planner_ros.nodes.managed import ManagedNode
from hybrid_planner_ros.nodes.conversions import frenet_from_pose, pose_from_vehicle_state, prediction_to_msg, track_msg_to_reference
from hybrid_planner_ros.prediction import PredictionConfig, predict_opponents
from hybrid_planner_ros.prediction import warm_up as warm_up_prediction
from hybrid_planner_ros.settings import setting
from hybrid_planner_ros.track import Reference

THROTTLE_S = 2.0


@dataclass(frozen=True)
class PredictionNodeSettings:
    """The node's own parameters (the prediction's are PredictionConfig, section ``prediction``)."""

    frame_id: str = setting("frame of the predicted x, y")
    autostart: bool = setting("configure and activate at start (false: wait for the lifecycle transitions)", read_only=True)


class OpponentPredictionNode(ManagedNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("opponent_prediction", **kwargs)
        self.settings = NodeSettings(self, "opponent_prediction", PredictionNodeSettings, {"prediction": PredictionConfig})
        self.health = Health(self, inputs=("opponents",))
        self.start(self.settings.node.autostart)

    def reset_state(self) -> None:
        self.reference: Reference | None = None

    def configure(self) -> None:
        self.create_subscription(Track, "track", self.on_track, LATCHED_QOS)
        self.create_subscription(VehicleStateArray, "opponents", self.on_opponents, LATEST_QOS)
        self.pub = self.create_lifecycle_publisher(PredictionArray, "predictions", LATEST_QOS)

    def on_track(self, msg: Track) -> None:
        try:
            ref = self.reference = track_msg_to_reference(msg)
        except ValueError as err:
            self.get_logger().error(self.health.noted(f"ignoring invalid Track message: {err}"))
            return
        warm_up_prediction()  # before the report: the graph starts only once every node is ready
        self.health.track_built(ref.name, ref.length_m)

    def on_opponents(self, msg: VehicleStateArray) -> None:
        self.health.received("opponents")
        if not self.active:
            return  # inactive: nothing is predicted or published
        if self.reference is None:
            self.get_logger().warn("no track received yet: not predicting", throttle_duration_sec=THROTTLE_S)
            return
        ids, s, d, s_dot, d_dot, s_ddot = [], [], [], [], [], []
        for state in msg.states:
            pose = pose_from_vehicle_state(state)
            try:
                frenet = frenet_from_pose(pose, self.reference)
            except ValueError as err:
                self.get_logger().warn(f"skipping opponent '{state.id}': {err}", throttle_duration_sec=THROTTLE_S)
                continue
            ids.append(state.id)
            s.append(frenet.s_m)
            d.append(frenet.d_m)
            s_dot.append(frenet.s_dot_mps)
            d_dot.append(frenet.d_dot_mps)
            s_ddot.append(frenet.s_ddot_mps2)
        if not ids:
            self.pub.publish(PredictionArray(header=msg.header))
            return
        started = time.perf_counter()
        prediction = predict_opponents(
            self.reference, np.array(s), np.array(d), np.array(s_dot), self.settings["prediction"], np.array(d_dot), np.array(s_ddot)
        )
        self.pub.publish(prediction_to_msg(prediction, ids, self.settings.node.frame_id, msg.header.stamp))
        self.health.latency((time.perf_counter() - started) * 1e3)
        self.health.count("predictions")


def main(args: list[str] | None = None) -> int:
    return run_node("opponent_prediction", OpponentPredictionNode, args)


if __name__ == "__main__":
    sys.exit(main())
