"""ROS-free multi-agent racing simulator: kinematic single-track cars tracking their planners' trajectories,
separating-axis collisions, seeded scenarios and episode metrics (see docs/simulator.md)."""

from hybrid_planner_ros.sim.config import (
    CollisionMode,
    ControllerConfig,
    SimConfig,
    StartAcceleration,
    TrackingMode,
    as_published_planner,
    load_sim_config,
    opponent_planner_config,
)
from hybrid_planner_ros.sim.contacts import CONTACT_LOOKBACK_S, ContactEvent
from hybrid_planner_ros.sim.controller import lookahead_points, tracking_commands
from hybrid_planner_ros.angles import wrap_angle
from hybrid_planner_ros.sim.dynamics import AgentStates, BicycleParams, rear_axle, slip_angle, step_bicycle
from hybrid_planner_ros.sim.geometry import pair_indices, penetration_depth, rectangle_clearance, rectangle_corners, separating_axis_overlap
from hybrid_planner_ros.laps import wrap_gap
from hybrid_planner_ros.sim.metrics import EpisodeMetrics, ranks, summarize
from hybrid_planner_ros.sim.policies import ConstantSpeedPolicy, IRPProvider, Observation, Policy, SamplingPolicy
from hybrid_planner_ros.sim.runner import BaselinePolicyFactory, cached_planner, cached_reference, cached_vehicle, episode_seeds, run_episodes
from hybrid_planner_ros.sim.scenarios import (
    Hairpin,
    RandomSettings,
    Scenario,
    ScenarioSettings,
    T1Settings,
    T5Settings,
    balanced_grid_positions,
    find_hairpin,
    find_main_straight,
    load_scenario_settings,
    low_curvature_stretches,
    randomized_scenarios,
    t1_defence,
    t5_defence,
)
from hybrid_planner_ros.sim.simulator import EpisodeLog, EpisodeResult, Simulator, frenet_derivatives, initial_agent_states
from hybrid_planner_ros.sim.trajectory import Trajectory, TrajectoryBatch, interp_rows

__all__ = [
    "AgentStates",
    "BaselinePolicyFactory",
    "BicycleParams",
    "CONTACT_LOOKBACK_S",
    "CollisionMode",
    "ConstantSpeedPolicy",
    "ContactEvent",
    "ControllerConfig",
    "EpisodeLog",
    "EpisodeMetrics",
    "EpisodeResult",
    "Hairpin",
    "IRPProvider",
    "Observation",
    "Policy",
    "RandomSettings",
    "SamplingPolicy",
    "Scenario",
    "ScenarioSettings",
    "SimConfig",
    "Simulator",
    "StartAcceleration",
    "T1Settings",
    "T5Settings",
    "TrackingMode",
    "Trajectory",
    "TrajectoryBatch",
    "balanced_grid_positions",
    "cached_planner",
    "cached_reference",
    "cached_vehicle",
    "episode_seeds",
    "find_hairpin",
    "find_main_straight",
    "frenet_derivatives",
    "initial_agent_states",
    "interp_rows",
    "load_scenario_settings",
    "as_published_planner",
    "load_sim_config",
    "opponent_planner_config",
    "lookahead_points",
    "low_curvature_stretches",
    "pair_indices",
    "penetration_depth",
    "randomized_scenarios",
    "ranks",
    "rear_axle",
    "rectangle_clearance",
    "slip_angle",
    "rectangle_corners",
    "run_episodes",
    "separating_axis_overlap",
    "step_bicycle",
    "summarize",
    "t1_defence",
    "t5_defence",
    "tracking_commands",
    "wrap_angle",
    "wrap_gap",
]
