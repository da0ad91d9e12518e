"""hybrid_planner_ros: a Frenet sampling planner with game-theoretic guidance, as a ROS 2 node graph.

The subpackages other than ``nodes`` form the ROS-free core (numpy and torch only).
"""

__version__ = "0.1.0"
