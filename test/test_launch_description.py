"""launch/race.launch.py and hybrid-race start one graph: the launch arguments are the graph description's
options, and the launched nodes are what race_graph gives for them. The ros2 launch system is not on pip;
what it adds (building the launch_ros actions from these arguments) is not run here (docs/integration.md)."""

import importlib.util
import os

import pytest

from conftest import REPO
from hybrid_planner_ros.tools import graph
from hybrid_planner_ros.tools.race import parse_arguments, race_options


@pytest.fixture(scope="module")
def launch_file():
    spec = importlib.util.spec_from_file_location("race_launch", REPO / "launch" / "race.launch.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_launch_arguments_are_the_graph_options(launch_file):
    text = (REPO / "launch" / "race.launch.py").read_text()
    assert "RACE_OPTIONS" in text and "launch_node_arguments" in text
    assert "from hybrid_planner_ros.tools.graph import race_graph" in text


def test_launched_nodes_are_the_race_graph(launch_file, tmp_path):
    options = {"track": "YasMarina", "scenario": "T5", "planner": "hybrid", "w_strat": "5.0", "namespace": "car1"}
    launched = launch_file.launch_node_arguments(options, "/share/hybrid_planner_ros")
    nodes = graph.race_graph(options)
    assert (
        [k["executable"] for k in launched]
        == [n.executable for n in nodes]
        == ["track_server", "recorder", "opponent_prediction", "irp_inference", "sampling_planner", "simulator"]
    )
    for kwargs, node in zip(launched, nodes):
        assert kwargs["parameters"][0] == os.path.join("/share/hybrid_planner_ros", "config", f"{node.executable}.yaml")
        assert kwargs["parameters"][-1] == node.parameters and kwargs["remappings"] == list(node.remaps.items())
        assert kwargs["namespace"] == "car1"
    planner = next(k for k in launched if k["executable"] == "sampling_planner")["parameters"][-1]
    assert planner["mode"] == "hybrid" and planner["planner.w_strat"] == 5.0


def test_hybrid_race_and_launch_defaults_start_the_same_nodes(tmp_path):
    """hybrid-race's options with no arguments are the launch defaults (plus the run folder's bag and summary)."""
    args = parse_arguments(["--domain-id", "1"])
    options = race_options(args, tmp_path)
    assert {k: v for k, v in options.items() if k not in ("bag", "summary_file")} == {
        k: v for k, v in graph.default_options().items() if k not in ("bag", "summary_file")
    }
    planner = next(n for n in graph.race_graph(graph.default_options()) if n.executable == "sampling_planner")
    # The evaluated default is the nodes' own (config/sampling_planner.yaml): nothing overrides the weight or the schedule.
    assert planner.parameters["mode"] == "hybrid" and "planner.w_strat" not in planner.parameters
    assert "schedule.enabled" not in planner.parameters
    assert not any(k.startswith("planner.collision") for k in planner.parameters)  # the ego's own contact check


def test_the_graphs_baseline_is_the_studies_baseline_the_published_planner_the_opponents_drive():
    from hybrid_planner_ros.sim.config import load_sim_config

    planner = next(n for n in graph.race_graph({"planner": "baseline"}) if n.executable == "sampling_planner")
    assert planner.parameters["mode"] == "baseline"
    given = {k: v for k, v in planner.parameters.items() if k.startswith("planner.")}
    assert given == {f"planner.{k}": v for k, v in load_sim_config().opponent_planner}
    assert given["planner.collision_horizon_s"] == 0.0
    # ... and it plans against the opponents' prediction: without the ego's braking part
    prediction = next(n for n in graph.race_graph({"planner": "baseline"}) if n.executable == "opponent_prediction")
    assert prediction.parameters["prediction.brake_hold_s"] == 0.0
    hybrid = next(n for n in graph.race_graph({}) if n.executable == "opponent_prediction")
    assert not any(k.startswith("prediction.") for k in hybrid.parameters)  # config/opponent_prediction.yaml's


def test_bad_options_are_refused_by_name():
    with pytest.raises(ValueError, match="planner must be one of"):
        graph.race_graph({"planner": "aggressive"})
    with pytest.raises(ValueError, match="unknown race options"):
        graph.race_graph({"trak": "Monza"})
    with pytest.raises(ValueError, match="w_strat must be a number"):
        graph.race_graph({"w_strat": "ten"})


def test_the_graph_takes_the_scenarios_ego_speed_scale_without_building_the_track():
    from hybrid_planner_ros.sim.episodes import build_scenario, scenario_ego_p_vel
    from hybrid_planner_ros.sim.runner import cached_reference, cached_vehicle

    for name in ("T1", "T5", "random"):
        built = build_scenario(name, cached_reference("YasMarina"), cached_vehicle(), 3)
        assert scenario_ego_p_vel(name) == built.p_vel[0]
        planner = next(n for n in graph.race_graph({"scenario": name}) if n.executable == "sampling_planner")
        assert planner.parameters["p_vel"] == built.p_vel[0]
