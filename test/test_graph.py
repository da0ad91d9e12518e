"""The whole node graph: in one process on one executor (and equal to the core run), and as processes via hybrid-race."""

import json
import os
import subprocess

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from conftest import executable
from hybrid_planner_ros.nodes.irp_inference import IRPInference
from hybrid_planner_ros.nodes.opponent_prediction import OpponentPredictionNode
from hybrid_planner_ros.nodes.sampling_planner import SamplingPlannerNode
from hybrid_planner_ros.nodes.simulator import SimulatorNode
from hybrid_planner_ros.nodes.track_server import TrackServer
from hybrid_planner_ros.sim.config import load_sim_config
from hybrid_planner_ros.sim.episodes import build_scenario, scenario_policies
from hybrid_planner_ros.sim.policies import SamplingPolicy
from hybrid_planner_ros.sim.runner import cached_planner, cached_reference, cached_vehicle
from hybrid_planner_ros.sim.simulator import Simulator
from hybrid_planner_ros.planning.config import load_planner_config

DURATION_S = 2.0


def params(**values):
    return [Parameter(k, value=v) for k, v in values.items()]


def run_graph_in_process(scenario_name, duration_s, seed):
    rclpy.init()
    try:
        executor = SingleThreadedExecutor()
        scenario = build_scenario(scenario_name, cached_reference("YasMarina"), cached_vehicle(), 0, duration_s)
        sim_time = {"use_sim_time": True}
        nodes = [
            TrackServer(parameter_overrides=params(track_name="YasMarina")),
            OpponentPredictionNode(parameter_overrides=params(**sim_time)),
            IRPInference(parameter_overrides=params(**sim_time, raceline_only=True, sync_state=True)),
            SamplingPlannerNode(parameter_overrides=params(**sim_time, w_strat=0.0, p_vel=scenario.p_vel[0], wait_for_predictions_s=2.0),
                                cli_args=["--ros-args", "-r", "trajectory:=ego/trajectory"]),
        ]
        sim = SimulatorNode(executor=executor, parameter_overrides=params(scenario=scenario_name, duration_s=duration_s, seed=seed, settle_s=0.3))
        for node in nodes + [sim]:
            executor.add_node(node)
        summary = sim.run()
        executor.shutdown()
        for node in nodes + [sim]:
            node.destroy_node()
        return summary
    finally:
        rclpy.try_shutdown()


def run_core(scenario_name, duration_s, seed):
    ref, vehicle = cached_reference("YasMarina"), cached_vehicle()
    scenario = build_scenario(scenario_name, ref, vehicle, 0, duration_s)
    planner = cached_planner("YasMarina", load_planner_config())
    policies = scenario_policies(scenario, SamplingPolicy(planner, w_strat=0.0, p_vel=scenario.p_vel[0]))
    return Simulator(ref, vehicle, scenario, policies, load_sim_config(), seed).run().metrics


def test_in_process_graph_equals_the_core_run():
    graph = run_graph_in_process("T1", DURATION_S, seed=3)
    core = run_core("T1", DURATION_S, seed=3)
    metrics = graph["metrics"]
    assert graph["trajectory_timeouts"] == 0
    assert metrics["steps"] == core.steps == int(DURATION_S / 0.05)
    assert metrics["progress_m"] == pytest.approx(list(core.progress_m), abs=1e-6)
    assert metrics["delta_position"] == core.delta_position
    assert metrics["ego_collision_events"] == core.ego_collision_events
    assert metrics["min_clearance_m"] == pytest.approx(core.min_clearance_m, abs=1e-6)


def test_core_runs_are_deterministic():
    assert run_core("T5", 1.5, seed=1) == run_core("T5", 1.5, seed=1)


def test_hybrid_race_over_processes_records_irp_at_20hz_and_a_trajectory_per_step(tmp_path):
    domain = str((int(os.environ["ROS_DOMAIN_ID"]) + 2) % 200)
    result = subprocess.run([executable("hybrid-race"), "--scenario", "T1", "--duration", "3", "--out", str(tmp_path),
                             "--domain-id", domain, "--raceline-irp"], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    summary = json.loads(next(tmp_path.glob("race_T1_hybrid_*/summary.json")).read_text())
    bag = summary["race"]["bag"]
    assert bag["steps"] == 61 and bag["steps_with_trajectory"] == bag["steps"]
    assert 19.0 <= bag["irp_rate_hz"] <= 21.0
    assert summary["trajectory_timeouts"] == 0
    assert next(tmp_path.glob("race_T1_hybrid_*/race.png")).stat().st_size > 10_000
    assert "IRP rate" in result.stdout and "positions: ego P1" in result.stdout
    # Replay determinism: the recorded race fed into fresh nodes gives the recorded trajectories back.
    bag = next(tmp_path.glob("race_T1_hybrid_*/bag"))
    replan = subprocess.run([executable("hybrid-bag"), "replan", str(bag)], capture_output=True, text=True, timeout=300,
                            env={**os.environ, "ROS_DOMAIN_ID": domain})
    assert replan.returncode == 0, replan.stdout + replan.stderr
    report = json.loads(replan.stdout)
    assert report["compared"] == 61 and report["missing"] == 0 and report["max_position_diff_m"] <= 1e-6
