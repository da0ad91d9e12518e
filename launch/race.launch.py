"""ros2 launch hybrid_planner_ros race.launch.py [track:=YasMarina] [planner:=hybrid|baseline] [w_strat:=10.0] ...

The race graph of `hybrid-race`, from the same description (hybrid_planner_ros.tools.graph): every launch
argument is one of its RACE_OPTIONS (`ros2 launch ... --show-args` lists them with their defaults), and
the nodes and their parameters are what ``race_graph`` returns for the chosen values, so the two entry
points cannot drift apart. The defaults run the hybrid planner with the schedule (config/sampling_planner.yaml).
The launch ends by itself when the simulator finishes the episode; Ctrl-C stops every node (SIGINT), and
the recorder closes its bag with metadata.yaml.

``launch_node_arguments`` holds everything but the construction of the launch_ros actions, so it is
tested without the ros2 launch system (test/test_launch_description.py).
"""

from __future__ import annotations

PACKAGE = "hybrid_planner_ros"


def launch_node_arguments(options: dict[str, str], share_dir: str) -> list[dict]:
    """The keyword arguments of one launch_ros Node per node of ``race_graph(options)``: its
    config/<node>.yaml from the package share, then the graph's parameters, remaps and namespace."""
    import os

    from hybrid_planner_ros.tools.graph import race_graph

    out = []
    for node in race_graph(options):
        out.append(
            {
                "package": PACKAGE,
                "executable": node.executable,
                "name": node.executable,
                "namespace": node.namespace,
                "output": "screen",
                "parameters": [os.path.join(share_dir, "config", f"{node.executable}.yaml"), *node.params_files, dict(node.parameters)],
                "remappings": list(node.remaps.items()),
            }
        )
    return out


def generate_launch_description():
    from ament_index_python.packages import get_package_share_directory
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
    from launch.event_handlers import OnProcessExit
    from launch.events import Shutdown
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    from hybrid_planner_ros.tools.graph import RACE_OPTIONS

    def nodes(context):
        options = {o.name: LaunchConfiguration(o.name).perform(context) for o in RACE_OPTIONS}
        described = launch_node_arguments(options, get_package_share_directory(PACKAGE))
        actions = [Node(**kwargs) for kwargs in described]
        simulator = actions[[kwargs["executable"] for kwargs in described].index("simulator")]
        # The race is the simulator's episode: when it ends, so does the launch.
        stop = RegisterEventHandler(OnProcessExit(target_action=simulator, on_exit=[EmitEvent(event=Shutdown(reason="episode finished"))]))
        return [*actions, stop]

    arguments = [
        DeclareLaunchArgument(o.name, default_value=o.default, description=o.help, **({"choices": list(o.choices)} if o.choices else {}))
        for o in RACE_OPTIONS
    ]
    return LaunchDescription([*arguments, OpaqueFunction(function=nodes)])
