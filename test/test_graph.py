"""The whole node graph: in one process on one executor (and equal to the core run), and as processes via hybrid-race."""

import json
import os
import subprocess
import time

import numpy as np
import pytest
import rclpy
from hybrid_planner_msgs.msg import Trajectory
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile

from conftest import executable
from hybrid_planner_ros.game.providers import GameIRP
from hybrid_planner_ros.nodes.irp_inference import IRPInference
from hybrid_planner_ros.nodes.opponent_prediction import OpponentPredictionNode
from hybrid_planner_ros.nodes.sampling_planner import SamplingPlannerNode
from hybrid_planner_ros.nodes.simulator import SimulatorNode
from hybrid_planner_ros.nodes.track_server import TrackServer
from hybrid_planner_ros.paths import default_model_path
from hybrid_planner_ros.sim.config import load_sim_config
from hybrid_planner_ros.sim.episodes import build_scenario, scenario_policies
from hybrid_planner_ros.sim.policies import SamplingPolicy
from hybrid_planner_ros.sim.runner import cached_planner, cached_reference, cached_vehicle
from hybrid_planner_ros.sim.simulator import Simulator
from hybrid_planner_ros.planning.config import load_planner_config
from hybrid_planner_ros.planning.schedule import load_schedule

DURATION_S = 2.0


def params(**values):
    return [Parameter(k, value=v) for k, v in values.items()]


class TrajectoryLog(Node):
    """Collects the ego's trajectories by stamp (the last one per stamp wins, as in the simulator)."""

    def __init__(self):
        super().__init__("trajectory_log")
        self.by_stamp = {}
        self.create_subscription(Trajectory, "ego/trajectory", self.on_trajectory, QoSProfile(depth=100))

    def on_trajectory(self, msg):
        self.by_stamp[round(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec, 6)] = msg


def run_graph_in_process(scenario_name, duration_s, seed, hybrid=False, solve_period_s=None, at_step=None, every_state=False):
    """The whole graph on one executor; ``at_step(step, client_node, executor)`` runs before each simulator step.
    As hybrid-race runs it, the planner plans the replanning instants only and the simulator steps on the IRP
    node's answer between them; ``every_state``: the planner plans every state and the simulator waits for each
    trajectory. Returns (summary, {stamp: Trajectory})."""
    replan_period_s = load_sim_config().replan_period_s
    protocol = (
        ({}, {"wait_between_replans": "trajectory"}) if every_state else ({"plan_period_s": replan_period_s}, {"wait_between_replans": "strategy"})
    )
    rclpy.init()
    try:
        executor = SingleThreadedExecutor()
        scenario = build_scenario(scenario_name, cached_reference("YasMarina"), cached_vehicle(), 0, duration_s)
        sim_time = {"use_sim_time": True}
        planner_mode = {"mode": "hybrid", "wait_for_irp_s": 5.0} if hybrid else {"mode": "baseline"}
        log = TrajectoryLog()
        nodes = [
            TrackServer(parameter_overrides=params(track="YasMarina")),
            OpponentPredictionNode(parameter_overrides=params(**sim_time)),
            IRPInference(
                parameter_overrides=params(
                    **sim_time,
                    raceline_only=not hybrid,
                    sync_state=True,
                    wait_for_opponents_s=5.0,
                    solve_period_s=replan_period_s if solve_period_s is None else solve_period_s,
                )
            ),
            SamplingPlannerNode(
                parameter_overrides=params(**sim_time, **planner_mode, **protocol[0], p_vel=scenario.p_vel[0], wait_for_predictions_s=5.0),
                cli_args=["--ros-args", "-r", "trajectory:=ego/trajectory"],
            ),
            log,
        ]
        sim = SimulatorNode(
            executor=executor, parameter_overrides=params(scenario=scenario_name, duration_s=duration_s, seed=seed, settle_s=0.3, **protocol[1])
        )
        for node in nodes + [sim]:
            executor.add_node(node)
        if at_step is not None:
            step = sim.sim.step
            sim.sim.step = lambda: (at_step(sim.sim.step_count, log, executor), step())
        summary = sim.run()
        last = round(summary["metrics"]["steps"] * load_sim_config().dt_s - replan_period_s, 6)
        deadline = time.monotonic() + 5.0
        while last not in log.by_stamp and time.monotonic() < deadline:  # the log takes the last plan after the simulator
            executor.spin_once(timeout_sec=0.05)
        executor.shutdown()
        for node in nodes + [sim]:
            node.destroy_node()
        return summary, log.by_stamp
    finally:
        rclpy.try_shutdown()


class RecordingPolicy:
    """The ego's policy in the core run, keeping every plan by time."""

    def __init__(self, inner):
        self.inner, self.plans = inner, {}

    def __call__(self, agent_index, observation):
        result = self.inner(agent_index, observation)
        self.plans[round(observation.time_s, 6)] = result
        return result


def run_core(scenario_name, duration_s, seed, hybrid=False):
    ref, vehicle = cached_reference("YasMarina"), cached_vehicle()
    scenario = build_scenario(scenario_name, ref, vehicle, 0, duration_s)
    config, sim = load_planner_config(), load_sim_config()
    planner = cached_planner("YasMarina", config)
    if hybrid:  # what the node runs by default: GameIRP's guidance engine, planner.w_strat, the schedule
        ego = SamplingPolicy(
            planner, w_strat=config.w_strat, p_vel=scenario.p_vel[0], irp_provider=GameIRP(default_model_path(), ref), schedule=load_schedule()
        )
    else:
        ego = SamplingPolicy(planner, w_strat=0.0, p_vel=scenario.p_vel[0])
    recording = RecordingPolicy(ego)
    metrics = (
        Simulator(ref, vehicle, scenario, scenario_policies(scenario, recording, opponent_planner=sim.opponent_planner), sim, seed).run().metrics
    )
    return metrics, recording.plans


def max_plan_difference_m(graph_plans, core_plans):
    """Largest distance between the graph's and the core's planned positions at every replanning instant."""
    worst = 0.0
    for t, plan in core_plans.items():
        msg = graph_plans[t]
        x, y = np.array([p.x for p in msg.points]), np.array([p.y for p in msg.points])
        worst = max(worst, float(np.max(np.hypot(x - plan.x_m, y - plan.y_m))))
    return worst


def assert_same_episode(graph, core):
    metrics = graph["metrics"]
    assert graph["trajectory_timeouts"] == 0
    assert metrics["steps"] == core.steps
    assert metrics["progress_m"] == pytest.approx(list(core.progress_m), abs=1e-6)
    assert metrics["delta_position"] == core.delta_position and metrics["end_rank"] == core.end_rank
    assert metrics["ego_collision_events"] == core.ego_collision_events
    assert metrics["min_clearance_m"] == pytest.approx(core.min_clearance_m, abs=1e-6)


@pytest.mark.parametrize("every_state", [False, True])
def test_in_process_graph_equals_the_core_run(every_state):
    """Either protocol: the planner plans the replanning instants (hybrid-race's), or every state, each waited for."""
    graph, graph_plans = run_graph_in_process("T1", DURATION_S, seed=3, every_state=every_state)
    core, core_plans = run_core("T1", DURATION_S, seed=3)
    assert core.steps == int(DURATION_S / 0.05)
    assert_same_episode(graph, core)
    assert max_plan_difference_m(graph_plans, core_plans) < 1e-6
    # A plan for every state, or for each replanning instant only (t = 0, 0.1, .., the last replanning step).
    assert len(graph_plans) == (core.steps if every_state else len(core_plans))


@pytest.mark.parametrize("scenario", ["T1", "T5"])
def test_hybrid_graph_equals_the_core_hybrid_run(scenario):
    """The shipped hybrid (game model, schedule, w_strat from config/) over the real nodes, IRP at 20 Hz and
    theta* solved at the replanning instants as hybrid-race runs it, gives the core's trajectories to 1e-6 m."""
    duration = 3.0
    graph, graph_plans = run_graph_in_process(scenario, duration, seed=0, hybrid=True)
    core, core_plans = run_core(scenario, duration, seed=0, hybrid=True)
    strategy_costs = [graph_plans[t].strategy_cost for t in core_plans]
    assert max(strategy_costs) > 0.0  # the guidance is active, not the baseline
    assert_same_episode(graph, core)
    assert max_plan_difference_m(graph_plans, core_plans) < 1e-6


def test_a_live_w_strat_change_takes_effect_from_the_next_cycle():
    """planner.w_strat set mid-race over the node's set_parameters service (what `ros2 param set` calls):
    the recorded strategy cost is non-zero before and exactly zero from the next plan on; an out-of-range
    value is refused with its reason."""
    switch_step = 30  # t = 1.5 s
    replies = []

    def set_parameter(node, executor, name, value):
        client = node.create_client(SetParameters, "/sampling_planner/set_parameters")
        assert client.wait_for_service(timeout_sec=5.0)
        future = client.call_async(SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()]))
        executor.spin_until_future_complete(future, timeout_sec=5.0)
        return future.result().results[0]

    def at_step(step, node, executor):
        if step == switch_step:
            replies.append(set_parameter(node, executor, "planner.w_strat", 0.0))
            replies.append(set_parameter(node, executor, "planner.w_strat", -1.0))

    _, plans = run_graph_in_process("T1", 3.0, seed=0, hybrid=True, at_step=at_step)
    accepted, refused = replies
    assert accepted.successful
    assert not refused.successful and "planner.w_strat" in refused.reason
    switch_t = switch_step * 0.05  # the plan for this state was published before the change; the next one follows it
    before = [m.strategy_cost for t, m in plans.items() if t <= switch_t]
    after = [m.strategy_cost for t, m in plans.items() if t > switch_t]
    assert before and after and max(before) > 0.0
    assert all(c == 0.0 for c in after)


def test_core_runs_are_deterministic():
    assert run_core("T5", 1.5, seed=1)[0] == run_core("T5", 1.5, seed=1)[0]


def test_hybrid_race_over_processes_records_irp_at_20hz_and_a_trajectory_per_replanning_step(tmp_path):
    domain = str((int(os.environ["ROS_DOMAIN_ID"]) + 2) % 200)
    result = subprocess.run(
        [executable("hybrid-race"), "--scenario", "T1", "--duration", "3", "--out", str(tmp_path), "--domain-id", domain, "--raceline-irp"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    summary = json.loads(next(tmp_path.glob("race_T1_hybrid_*/summary.json")).read_text())
    bag = summary["race"]["bag"]
    assert bag["steps"] == 61 and bag["steps_with_trajectory"] == 31  # the planner plans the replanning instants (0.1 s)
    assert bag["steps_without_predictions"] == 0 and bag["steps_without_irp"] == 0
    assert 19.0 <= bag["irp_rate_hz"] <= 21.0
    assert summary["trajectory_timeouts"] == 0
    assert next(tmp_path.glob("race_T1_hybrid_*/race.png")).stat().st_size > 10_000
    assert "IRP rate" in result.stdout and "positions: ego P1" in result.stdout
    # Replay determinism: the recorded race fed into fresh nodes gives the recorded trajectories back.
    bag = next(tmp_path.glob("race_T1_hybrid_*/bag"))
    replan = subprocess.run(
        [executable("hybrid-bag"), "replan", str(bag)], capture_output=True, text=True, timeout=300, env={**os.environ, "ROS_DOMAIN_ID": domain}
    )
    assert replan.returncode == 0, replan.stdout + replan.stderr
    report = json.loads(replan.stdout)
    assert report["compared"] == 31 and report["missing"] == 0 and report["max_position_diff_m"] <= 1e-6


def test_the_simulator_ends_with_an_error_when_the_planner_stops_answering():
    """The planner leaves the graph mid-race: after max_consecutive_timeouts steps without a trajectory the
    episode ends with one clear error instead of waiting trajectory_timeout_s per step for ever."""
    from hybrid_planner_ros.nodes.common import NodeStartupError

    rclpy.init()
    try:
        executor = SingleThreadedExecutor()
        planner = SamplingPlannerNode(
            parameter_overrides=params(use_sim_time=True, mode="baseline", wait_for_predictions_s=2.0),
            cli_args=["--ros-args", "-r", "trajectory:=ego/trajectory"],
        )
        nodes = [
            TrackServer(parameter_overrides=params(track="YasMarina")),
            OpponentPredictionNode(parameter_overrides=params(use_sim_time=True)),
            planner,
        ]
        sim = SimulatorNode(
            executor=executor,
            parameter_overrides=params(scenario="T1", duration_s=5.0, settle_s=0.3, trajectory_timeout_s=0.3, max_consecutive_timeouts=3),
        )
        for node in nodes + [sim]:
            executor.add_node(node)
        step = sim.sim.step

        def step_and_drop_the_planner():
            if sim.sim.step_count == 6:
                executor.remove_node(planner)
            step()

        sim.sim.step = step_and_drop_the_planner
        started = time.monotonic()
        with pytest.raises(NodeStartupError, match="3 steps in a row"):
            sim.run()
        assert sim.timeouts == 3 and time.monotonic() - started < 30.0
        executor.shutdown()
        for node in nodes + [sim]:
            node.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_without_the_irp_nodes_answer_the_simulator_steps_on_after_the_timeout():
    """wait_between_replans 'strategy' with no IRP node on the graph: each state between replanning steps waits
    trajectory_timeout_s, is counted and warned, and the episode ends normally with the planner's answers."""
    rclpy.init()
    try:
        executor = SingleThreadedExecutor()
        nodes = [
            TrackServer(parameter_overrides=params(track="YasMarina")),
            OpponentPredictionNode(parameter_overrides=params(use_sim_time=True)),
            SamplingPlannerNode(
                parameter_overrides=params(use_sim_time=True, mode="baseline", wait_for_predictions_s=2.0, plan_period_s=0.1),
                cli_args=["--ros-args", "-r", "trajectory:=ego/trajectory"],
            ),
        ]
        sim = SimulatorNode(
            executor=executor,
            parameter_overrides=params(scenario="T1", duration_s=0.3, settle_s=0.3, trajectory_timeout_s=0.2, wait_between_replans="strategy"),
        )
        for node in nodes + [sim]:
            executor.add_node(node)
        summary = sim.run()
        assert summary["metrics"]["steps"] == 6
        assert summary["trajectory_timeouts"] == 0 and summary["strategy_timeouts"] == 3  # t = 0.05, 0.15, 0.25 s
        executor.shutdown()
        for node in nodes + [sim]:
            node.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_the_simulator_waits_for_a_recorder_of_every_topic_to_subscribe_to_each_published_one(tmp_path):
    """wait_for_subscriber with no topic list: every topic that has a publisher, one that appears after the
    recorder's last discovery included (as the planner's trajectory does at its configure); a topic nobody
    publishes is not waited for, and a listed one only once it has a publisher."""
    from hybrid_planner_ros.nodes.recorder import Recorder

    rclpy.init()
    try:
        executor = SingleThreadedExecutor()
        recorder = Recorder(parameter_overrides=params(output=str(tmp_path / "bag"), discovery_period_s=60.0))  # no discovery tick in the test
        sim = SimulatorNode(executor=executor, parameter_overrides=params(scenario="T1", wait_for_subscriber="recorder"))
        late = Node("late_publisher")
        for node in (recorder, sim, late):
            executor.add_node(node)
        late.create_publisher(Trajectory, "late/trajectory", QoSProfile(depth=1))
        late.create_subscription(Trajectory, "nobody/publishes", lambda msg: None, QoSProfile(depth=1))

        def spin_until(condition, what):
            deadline = time.monotonic() + 10.0
            while not condition():
                assert time.monotonic() < deadline, what
                executor.spin_once(timeout_sec=0.05)

        spin_until(lambda: sim.count_publishers("/late/trajectory") > 0 and sim.count_subscribers("/nobody/publishes") > 0, "graph not updated")
        missing = sim.unsubscribed_topics()
        assert "/late/trajectory" in missing and "/clock" in missing  # both appeared after the recorder's discovery
        assert "/nobody/publishes" not in missing and "/rosout" not in missing and "/parameter_events" not in missing
        recorder.discover()
        spin_until(lambda: not sim.unsubscribed_topics(), f"still waiting for {sim.unsubscribed_topics()}")
        sim.wait_for_subscriber_topics = ["late/trajectory", "nobody/publishes", "ego/state"]
        assert sim.unsubscribed_topics() == []
        late.create_publisher(Trajectory, "nobody/publishes", QoSProfile(depth=1))
        spin_until(lambda: sim.unsubscribed_topics() == ["/nobody/publishes"], "the listed topic's new publisher not seen")
        executor.shutdown()
        for node in (recorder, sim, late):
            node.destroy_node()
    finally:
        rclpy.try_shutdown()
