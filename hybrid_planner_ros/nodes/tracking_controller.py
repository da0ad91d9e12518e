"""tracking_controller: follows the planner's Trajectory and commands the car as ackermann_msgs/AckermannDriveStamped.

The law is the simulator's own (``sim.controller.track_one``: rear-axle pure pursuit on the planned path,
the plan's acceleration fed forward plus a P term on its speed), with its settings from config/sim.yaml, so
a race driven through this node is driven as the simulator would drive it. On each ``odom`` (nav_msgs/
Odometry, in ``frame_id``) the node publishes one command on ``drive`` stamped with that state's stamp:
steering_angle, speed (the plan's at t + dt) and acceleration.

Lockstep (``wait_for_trajectory_s`` > 0): a planner that answers every state with a trajectory stamped
like it (the graph's sampling_planner) is waited for, so each command follows the plan made from the very
state it answers; after the wait the newest trajectory is followed and that is warned about. With 0 the
newest trajectory is followed at once (a planner on its own clock). No trajectory yet: no command.
"""

from __future__ import annotations

import sys
import time
from collections import OrderedDict

from ackermann_msgs.msg import AckermannDriveStamped
from hybrid_planner_msgs.msg import Trajectory
from std_msgs.msg import Header

from hybrid_planner_ros.nodes.endpoints import QuietNode
from hybrid_planner_ros.nodes.common import LATEST_QOS, NodeStartupError, declare, run_node, subscribe_odometry, wait_timer
from hybrid_planner_ros.nodes.conversions import s_to_stamp, stamp_to_s, trajectory_msg_to_plan
from hybrid_planner_ros.nodes.health import Health
from hybrid_planner_ros.sim.config import load_sim_config
from hybrid_planner_ros.sim import kernels
from hybrid_planner_ros.sim.controller import track_one
from hybrid_planner_ros.sim.dynamics import BicycleParams
from hybrid_planner_ros.assets import cached_vehicle
from hybrid_planner_ros.sim.trajectory import Trajectory as PlannedTrajectory

THROTTLE_S = 2.0
KEPT_POSES = 64  # poses kept by stamp: a trajectory is followed from the pose it was planned from


class TrackingControllerNode(QuietNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("tracking_controller", **kwargs)
        self.agent_id = declare(
            self, "tracking_controller", "agent_id", "the car: <agent_id>/odom and <agent_id>/trajectory in, <agent_id>/drive out"
        )
        self.frame_id = declare(self, "tracking_controller", "frame_id", "frame the odometry and the trajectory must be in (the track's)")
        self.wait_s = declare(
            self,
            "tracking_controller",
            "wait_for_trajectory_s",
            "lockstep: hold a state until the trajectory planned from it arrives (wall, at most); 0 = follow the newest at once [s]",
            0.0,
            60.0,
        )
        sim_config = declare(self, "tracking_controller", "sim_config", "the law's settings (controller_*, dt_s); '' = config/sim.yaml")
        try:
            config = load_sim_config(sim_config or None)
        except (ValueError, FileNotFoundError) as err:
            raise NodeStartupError(str(err)) from None
        self.law, self.dt_s = config.controller, config.dt_s
        self.params = BicycleParams.from_vehicle(cached_vehicle(), config.rear_axle_to_centre_m)
        kernels.warm_up()  # the law's compiled loop, loaded now rather than at the first pose
        self.poses: OrderedDict[float, dict] = OrderedDict()
        self.pending: dict | None = None
        self.held_since = 0.0
        self.trajectory: tuple[float, PlannedTrajectory] | None = None
        self.health = Health(self, inputs=("odom", "trajectory"), warn_counters=("followed an older trajectory",))
        self.pub = self.create_publisher(AckermannDriveStamped, f"{self.agent_id}/drive", LATEST_QOS)
        self.create_subscription(Trajectory, f"{self.agent_id}/trajectory", self.on_trajectory, LATEST_QOS)
        subscribe_odometry(self, f"{self.agent_id}/odom", self.frame_id, self.on_pose, self.health.noted)
        self.wait_timer = wait_timer(self, self.on_wait_timer)
        self.get_logger().info(f"tracking {self.agent_id}/trajectory -> {self.agent_id}/drive (wait {self.wait_s:g} s)")

    def on_pose(self, pose: dict) -> None:
        self.health.received("odom")
        self.poses[round(pose["t_s"], 6)] = pose
        while len(self.poses) > KEPT_POSES:
            self.poses.popitem(last=False)
        self.pending, self.held_since = pose, time.monotonic()
        if self.wait_s == 0.0 or self.has_trajectory_for(pose["t_s"]):
            self.command_pending()
        else:
            self.wait_timer.reset()

    def on_trajectory(self, msg: Trajectory) -> None:
        self.health.received("trajectory")
        if msg.header.frame_id != self.frame_id:
            self.get_logger().error(
                self.health.noted(f"trajectory in frame {msg.header.frame_id!r}, expected {self.frame_id!r}: ignored"),
                throttle_duration_sec=THROTTLE_S,
            )
            return
        t_plan = stamp_to_s(msg.header.stamp)
        start = self.poses.get(round(t_plan, 6))
        try:
            plan = trajectory_msg_to_plan(msg)
        except ValueError as err:
            self.get_logger().error(self.health.noted(f"unusable trajectory ({err}): ignored"), throttle_duration_sec=THROTTLE_S)
            return
        if start is None:  # planned from a pose this node did not see: start the path at the plan's first point
            start = {"x_m": plan.x_m[0], "y_m": plan.y_m[0], "yaw_rad": plan.yaw_rad[0], "v_mps": plan.v_mps[0]}
            t_plan -= float(plan.t_s[0])
        # Odometry carries no acceleration: the plan's first one stands for its start (a 0 there would feed
        # forward a fraction of the planned acceleration over the first step).
        self.trajectory = (
            t_plan,
            PlannedTrajectory.from_plan_pose(plan, start["x_m"], start["y_m"], start["yaw_rad"], start["v_mps"], float(plan.ax_mps2[0])),
        )
        if self.pending is not None and self.has_trajectory_for(self.pending["t_s"]):
            self.command_pending()

    def has_trajectory_for(self, t_s: float) -> bool:
        return self.trajectory is not None and abs(self.trajectory[0] - t_s) < 1e-6

    def on_wait_timer(self) -> None:
        if self.pending is None:
            self.wait_timer.cancel()
        elif time.monotonic() - self.held_since >= self.wait_s:
            self.health.count("followed an older trajectory")
            self.get_logger().warn(
                f"no trajectory for t = {self.pending['t_s']:.2f} s after {self.wait_s:g} s: following the newest", throttle_duration_sec=THROTTLE_S
            )
            self.command_pending()

    def command_pending(self) -> None:
        pose, self.pending = self.pending, None
        self.wait_timer.cancel()
        if pose is None or self.trajectory is None:
            return
        started = time.perf_counter()
        t_plan, trajectory = self.trajectory
        steer, accel, speed = track_one(
            trajectory, pose["x_m"], pose["y_m"], pose["yaw_rad"], pose["v_mps"], pose["t_s"] - t_plan, self.params, self.law, self.dt_s
        )
        msg = AckermannDriveStamped(header=Header(stamp=s_to_stamp(pose["t_s"]), frame_id=f"{self.agent_id}/base_link"))
        msg.drive.steering_angle, msg.drive.speed, msg.drive.acceleration = steer, max(speed, 0.0), accel
        self.pub.publish(msg)
        self.health.count("commands")
        self.health.latency((time.perf_counter() - started) * 1e3)


def main(args: list[str] | None = None) -> int:
    return run_node("tracking_controller", TrackingControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
