"""Two probes of rclpy's executor behind docs/benchmarks.md ("graph", twelfth session).

    .venv/bin/python scripts/executor_probes.py event-handlers [--messages 4000]
    .venv/bin/python scripts/executor_probes.py events-executor

event-handlers: a lifecycle node with six subscriptions, four publishers and a 1 s timer, spun by rclpy.spin
in a process of its own, takes MESSAGES messages from a second process, once with rclpy's default QoS event
handlers on every endpoint and once without them (nodes/endpoints.py); prints the CPU per message taken.

events-executor: a lifecycle node spun by rclpy.experimental.EventsExecutor in a process of its own, asked from
a second process for a plain std_srvs/Trigger service, its lifecycle get_state and its list_parameters;
prints for each whether it was discovered and whether it answered within 5 s.

Each run takes a ROS domain of its own (ROS_DOMAIN_ID, default 150) on loopback; the child processes are
this script's own and are ended by it.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time


def _server(kind: str) -> None:
    import rclpy
    from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
    from rclpy.lifecycle import LifecycleNode
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Float64
    from std_srvs.srv import Trigger

    rclpy.init()
    node = LifecycleNode("probe")
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        node.create_service(Trigger, "plain", lambda request, response: response)
        executor = EventsExecutor()
        executor.add_node(node)
        executor.spin()
        return
    quiet = kind == "without"
    sub_kw = {"event_callbacks": SubscriptionEventCallbacks(use_default_callbacks=False)} if quiet else {}
    pub_kw = {"event_callbacks": PublisherEventCallbacks(use_default_callbacks=False)} if quiet else {}
    taken = {"n": 0, "cpu0": 0.0}

    def on_message(msg: Float64) -> None:
        if taken["n"] == 0:
            taken["cpu0"] = time.process_time()
        taken["n"] += 1
        if msg.data < 0.0:
            print(f"{kind} handlers: {taken['n']} messages, {(time.process_time() - taken['cpu0']) / taken['n'] * 1e6:.1f} us CPU each", flush=True)
            os._exit(0)

    node.create_subscription(Float64, "probe_in", on_message, QoSProfile(depth=1), **sub_kw)
    for k in range(5):
        node.create_subscription(Float64, f"probe_idle_{k}", lambda _: None, QoSProfile(depth=1), **sub_kw)
    for k in range(4):
        node.create_publisher(Float64, f"probe_out_{k}", QoSProfile(depth=1), **pub_kw)
    node.create_timer(1.0, lambda: None)
    rclpy.spin(node)


def _publisher(messages: int) -> None:
    import rclpy
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Float64

    rclpy.init()
    node = rclpy.create_node("probe_publisher")
    pub = node.create_publisher(Float64, "probe_in", QoSProfile(depth=1))
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    for k in range(messages):
        pub.publish(Float64(data=float(k)))
        time.sleep(0.0005)
    pub.publish(Float64(data=-1.0))
    time.sleep(0.5)


def _client() -> None:
    import rclpy
    from lifecycle_msgs.srv import GetState
    from rcl_interfaces.srv import ListParameters
    from std_srvs.srv import Trigger

    rclpy.init()
    node = rclpy.create_node("probe_client")
    for name, srv in (("plain", Trigger), ("probe/get_state", GetState), ("probe/list_parameters", ListParameters)):
        client = node.create_client(srv, name)
        found = client.wait_for_service(timeout_sec=5.0)
        future = client.call_async(srv.Request())
        rclpy.spin_until_future_complete(node, future, timeout_sec=5.0)
        print(f"{name}: discovered {found}, answered {future.done()}", flush=True)


def _child(*args: str) -> list[str]:
    return [sys.executable, __file__, "--child", *args]


def main() -> int:
    if sys.argv[1:2] == ["--child"]:  # one of the processes below
        role = sys.argv[2]
        if role == "server":
            _server(sys.argv[3])
        elif role == "publisher":
            _publisher(int(sys.argv[3]))
        else:
            _client()
        return 0
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("probe", choices=("event-handlers", "events-executor"))
    parser.add_argument("--messages", type=int, default=4000)
    args = parser.parse_args()
    env = {**os.environ, "ROS_DOMAIN_ID": os.environ.get("ROS_DOMAIN_ID", "150"), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    kinds = ("with", "without") if args.probe == "event-handlers" else ("events",)
    for kind in kinds:
        server = subprocess.Popen(_child("server", kind), env=env)
        try:
            if kind == "events":
                subprocess.run(_child("client"), env=env, timeout=60, check=False)
            else:
                subprocess.run(_child("publisher", str(args.messages)), env=env, timeout=120, check=False)
                server.wait(timeout=30)
        finally:
            if server.poll() is None:
                server.kill()  # the EventsExecutor's spin does not end on SIGINT in time
                server.wait()
    return 0


if __name__ == "__main__":
    sys.exit(main())
