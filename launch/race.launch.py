"""ros2 launch hybrid_planner_ros race.launch.py [track:=YasMarina] [use_sim_time:=true]

For teams that have the ros2 launch system: starts the project's nodes with their config/<node>.yaml.
The same graph as hybrid-race (which works from pip alone, without ros2 launch): track_server, recorder,
opponent_prediction, irp_inference, sampling_planner (the ego, remapped to ego/trajectory) and the
simulator, which owns /clock.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

NODES = ["track_server", "recorder", "opponent_prediction", "irp_inference", "sampling_planner", "simulator"]
REMAPS = {"sampling_planner": [("trajectory", "ego/trajectory"), ("trajectory_path", "ego/trajectory_path")]}
# The simulator takes its first step once the game and prediction nodes publish (they load a model first).
EXTRA = {"simulator": {"wait_for_topics": "irp,strategy,predictions"}}


def generate_launch_description() -> LaunchDescription:
    share = get_package_share_directory("hybrid_planner_ros")
    track = LaunchConfiguration("track")
    use_sim_time = LaunchConfiguration("use_sim_time")
    nodes = [
        Node(
            package="hybrid_planner_ros",
            executable=name,
            name=name,
            output="screen",
            parameters=[os.path.join(share, "config", f"{name}.yaml")]
            + ([{"use_sim_time": use_sim_time}] if name not in ("simulator", "track_server") else [])
            + ([{"track_name": track}] if name in ("track_server", "simulator") else [])
            + ([EXTRA[name]] if name in EXTRA else []),
            remappings=REMAPS.get(name, []),
        )
        for name in NODES
    ]
    return LaunchDescription(
        [
            DeclareLaunchArgument("track", default_value="YasMarina", description="vendored track name"),
            DeclareLaunchArgument("use_sim_time", default_value="true", description="follow the simulator's /clock"),
            *nodes,
        ]
    )
