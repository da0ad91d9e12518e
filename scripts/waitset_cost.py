"""What rclpy's executor costs a message as a node's wait set grows (docs/benchmarks.md, "Where the graph's step
goes"): one publisher and, in the same process, a subscriber node with one subscription and nothing else, then one
like sampling_planner (five subscriptions, the parameter services, two timers); each message is published and
spun for until taken, 2000 a block, three blocks; each node under rclpy's SingleThreadedExecutor and under the
project's LeanExecutor (nodes/executor.py), in alternating blocks.

    ROS_DOMAIN_ID=73 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python scripts/waitset_cost.py
"""

import time
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import UInt8MultiArray

from hybrid_planner_ros.nodes.endpoints import QuietNode
from hybrid_planner_ros.nodes.executor import LeanExecutor

rclpy.init()
pub_node = Node("wb_pub", start_parameter_services=False)
pub = pub_node.create_publisher(UInt8MultiArray, "wb_topic", 10)


def build(extra_subs, params, timers, name, executor_type):
    node = QuietNode(name, start_parameter_services=params)  # no QoS event handlers, as the graph's nodes
    got = []
    node.create_subscription(UInt8MultiArray, "wb_topic", lambda m: got.append(1), 10)
    for i in range(extra_subs):
        node.create_subscription(UInt8MultiArray, f"wb_other_{i}", lambda m: None, 10)
    for i in range(timers):
        node.create_timer(10.0, lambda: None)
    ex = executor_type()
    ex.add_node(node)
    return node, ex, got


def run(ex, got, n, timeout):
    # publish one message, spin until it is taken; time per message
    for _ in range(50):
        pub.publish(UInt8MultiArray(data=b"x" * 100))
        k = len(got)
        while len(got) == k:
            ex.spin_once(timeout_sec=timeout)
    t0 = time.perf_counter()
    for _ in range(n):
        pub.publish(UInt8MultiArray(data=b"x" * 100))
        k = len(got)
        while len(got) == k:
            ex.spin_once(timeout_sec=timeout)
    return (time.perf_counter() - t0) / n * 1e6


configs = {"small (1 sub)": (0, False, 0), "planner-like (5 subs, params, 2 timers)": (4, True, 2)}
executors = {"rclpy": SingleThreadedExecutor, "lean": LeanExecutor}
built = {
    (k, e): build(*v, name=f"wb_{i}_{e}", executor_type=executor_type)
    for i, (k, v) in enumerate(configs.items())
    for e, executor_type in executors.items()
}
for rep in range(3):
    for (k, e), (node, ex, got) in built.items():
        for timeout in (None, 0.01):
            print(rep, k, e, "timeout", timeout, f"{run(ex, got, 2000, timeout):.1f} us/message")
