"""Thin rclpy nodes over the core. Each is a console script, so `ros2 run hybrid_planner_ros <node>` works.

NODE_ENTRY_POINTS is read by setup.py and by the tests that check every node is installed.
"""

NODE_ENTRY_POINTS = {
    "track_server": "hybrid_planner_ros.nodes.track_server:main",
    "sampling_planner": "hybrid_planner_ros.nodes.sampling_planner:main",
    "recorder": "hybrid_planner_ros.nodes.recorder:main",
    "opponent_prediction": "hybrid_planner_ros.nodes.opponent_prediction:main",
    "bag_player": "hybrid_planner_ros.nodes.bag_player:main",
    "simulator": "hybrid_planner_ros.nodes.simulator:main",
    "irp_inference": "hybrid_planner_ros.nodes.irp_inference:main",
    "opponent_adapter": "hybrid_planner_ros.nodes.opponent_adapter:main",
    "tracking_controller": "hybrid_planner_ros.nodes.tracking_controller:main",
}
