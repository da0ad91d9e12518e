"""One parameter model: the YAML files, the declared parameters and what the core receives hold the same values;
live changes take effect or are refused with the reason; a bad start-up value is one line and exit 1."""

import subprocess

import pytest
import rclpy
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter

from conftest import executable
from hybrid_planner_ros.game.guidance import load_guidance_config
from hybrid_planner_ros.game.inference import load_ascent_config
from hybrid_planner_ros.game.irp import load_irp_config
from hybrid_planner_ros.nodes.irp_inference import IRPInference
from hybrid_planner_ros.nodes.opponent_prediction import OpponentPredictionNode
from hybrid_planner_ros.nodes.sampling_planner import SamplingPlannerNode
from hybrid_planner_ros.nodes.simulator import SimulatorNode
from hybrid_planner_ros.nodes.track_server import TrackServer
from hybrid_planner_ros.planning.config import load_planner_config
from hybrid_planner_ros.planning.schedule import load_schedule
from hybrid_planner_ros.prediction import load_prediction_config
from hybrid_planner_ros.settings import flatten, node_defaults, values_of
from hybrid_planner_ros.sim.config import load_sim_config

NODES = {
    "sampling_planner": (SamplingPlannerNode, {"planner": load_planner_config, "schedule": load_schedule}),
    "irp_inference": (IRPInference, {"guidance": load_guidance_config, "ascent": load_ascent_config, "irp": load_irp_config}),
    "opponent_prediction": (OpponentPredictionNode, {"prediction": load_prediction_config}),
    "simulator": (SimulatorNode, {}),
    "track_server": (TrackServer, {}),
}


@pytest.fixture()
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


def make(name, **overrides):
    cls, _ = NODES[name]
    extra = {"raceline_only": True} if name == "irp_inference" else {}
    return cls(parameter_overrides=[Parameter(k, value=v) for k, v in {**extra, **overrides}.items()])


@pytest.mark.parametrize("name", sorted(NODES))
def test_yaml_declared_parameters_and_core_settings_hold_the_same_values(ros, name):
    node = make(name)
    try:
        yaml_values = flatten(node_defaults(name))
        if name == "irp_inference":
            yaml_values["raceline_only"] = True  # set above: no model needed here
        declared = {p: node.get_parameter(p).value for p in node.settings.specs}
        assert declared == yaml_values  # every YAML key declared, nothing declared that the YAML lacks
        for section, loader in NODES[name][1].items():
            received = node.settings[section]
            assert received == loader()  # what the core gets is what the CLIs and the evaluation load
            core = values_of(received)
            assert core == {k.split(".", 1)[1]: v for k, v in yaml_values.items() if k.startswith(f"{section}.")}
        for spec in node.settings.specs.values():
            descriptor = node.describe_parameter(spec.name)
            assert descriptor.description, spec.name
            if descriptor.type == ParameterType.PARAMETER_DOUBLE:
                assert len(descriptor.floating_point_range) == 1, f"{spec.name} has no range"
            if descriptor.type == ParameterType.PARAMETER_INTEGER:
                assert len(descriptor.integer_range) == 1, f"{spec.name} has no range"
    finally:
        node.destroy_node()


def test_simulator_predicts_with_the_prediction_nodes_settings():
    assert load_sim_config().prediction == load_prediction_config()


def test_shipped_default_is_the_evaluated_best_hybrid_with_the_schedule():
    planner = node_defaults("sampling_planner")
    assert planner["mode"] == "hybrid" and planner["schedule"]["enabled"] is True
    assert planner["planner"]["w_strat"] == 10.0


def test_a_live_change_applies_or_is_refused_with_its_reason(ros):
    node = make("sampling_planner")
    try:
        version = node.settings.version
        [ok] = node.set_parameters([Parameter("planner.w_strat", value=0.0)])
        assert ok.successful and node.settings["planner"].w_strat == 0.0 and node.settings.version == version + 1
        [ok] = node.set_parameters([Parameter("planner.n_end_speeds", value=20)])
        assert ok.successful and node.settings["planner"].n_candidates == 600
        [out_of_range] = node.set_parameters([Parameter("planner.w_strat", value=-1.0)])
        assert not out_of_range.successful and "planner.w_strat" in out_of_range.reason
        [absurd] = node.set_parameters([Parameter("planner.w_strat", value=1e308)])
        assert not absurd.successful
        [wrong_type] = node.set_parameters([Parameter("planner.w_strat", value="abc")])
        assert not wrong_type.successful and "type" in wrong_type.reason.lower()
        [bad_choice] = node.set_parameters([Parameter("mode", value="aggressive")])
        assert not bad_choice.successful and "hybrid" in bad_choice.reason
        [read_only] = node.set_parameters([Parameter("ego_input", value="odom")])
        assert not read_only.successful and "read-only" in read_only.reason.lower()
        assert node.settings["planner"].w_strat == 0.0 and node.get_parameter("planner.w_strat").value == 0.0
        assert node.settings.node.mode == "hybrid" and node.settings.node.ego_input == "state"
    finally:
        node.destroy_node()


def test_a_change_that_breaks_a_cross_field_rule_is_refused(ros):
    node = make("irp_inference")
    try:
        [result] = node.set_parameters(
            [
                Parameter("irp.spacing_m", value=50.0),
            ]
        )
        assert result.successful  # 50 m of spacing on a 250 m horizon is allowed
        [result] = node.set_parameters([Parameter("irp.horizon_m", value=10.0)])
        assert not result.successful and "spacing_m" in result.reason
        assert node.settings["irp"].horizon_m == 250.0
        [result] = node.set_parameters([Parameter("ascent.max_iterations", value=5)])
        assert result.successful and node.settings["ascent"].max_iterations == 5
    finally:
        node.destroy_node()


def test_an_integer_for_a_double_at_start_is_taken_as_the_double(ros):
    node = make("sampling_planner", **{"planner.w_strat": 5, "p_vel": 1})
    try:
        assert node.settings["planner"].w_strat == 5.0 and node.get_parameter("planner.w_strat").value == 5.0
        assert node.settings.node.p_vel == 1.0
    finally:
        node.destroy_node()


@pytest.mark.parametrize(
    "argument, fragment",
    [
        ("planner.w_strat:=abc", "planner.w_strat must be a double"),
        ("planner.w_strat:=-5.0", "planner.w_strat"),
        ("mode:=aggressive", "mode must be one of"),
    ],
)
def test_a_bad_start_value_is_one_line_and_exit_1(argument, fragment):
    result = subprocess.run([executable("sampling_planner"), "--ros-args", "-p", argument], capture_output=True, text=True, timeout=60)
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sampling_planner: error:") and fragment in lines[0], result.stderr


@pytest.mark.parametrize(
    "executable_name, argument, fragment",
    [
        ("simulator", "trajectory_timeout_s:=-1.0", "trajectory_timeout_s"),
        ("simulator", "max_consecutive_timeouts:=0", "max_consecutive_timeouts"),
        ("simulator", "scenario:=T9", "scenario must be one of"),
        ("track_server", "ds_m:=0.0", "ds_m"),
    ],
)
def test_the_simulator_and_track_server_refuse_bad_start_values_in_one_line(executable_name, argument, fragment):
    result = subprocess.run([executable(executable_name), "--ros-args", "-p", argument], capture_output=True, text=True, timeout=120)
    assert result.returncode == 1, result.stderr
    lines = result.stderr.strip().splitlines()
    assert "Traceback" not in result.stderr and len(lines) == 1 and fragment in lines[0], result.stderr


def test_a_live_change_of_a_start_only_setting_is_refused_as_read_only(ros):
    node = make("simulator")
    try:
        [result] = node.set_parameters([Parameter("trajectory_timeout_s", value=5.0)])
        assert not result.successful and "read-only" in result.reason.lower() and node.timeout_s == 2.0
    finally:
        node.destroy_node()
