"""ROS-free core of the Frenet sampling planner (Werling primitives, soft checks, J_perf + w_strat J_strat)."""

from hybrid_planner_ros.planning.candidates import Candidates, PlannerTables, end_offsets, end_speeds, generate_candidates
from hybrid_planner_ros.planning.config import GGShape, PlannerConfig, load_planner_config
from hybrid_planner_ros.planning.cost import Costs, candidate_costs, opponents_at
from hybrid_planner_ros.planning.feasibility import Feasibility, check_feasibility
from hybrid_planner_ros.planning.kinematics import PathKinematics, frenet_kinematics
from hybrid_planner_ros.planning.planner import SamplingPlanner, braking_trajectory, plan
from hybrid_planner_ros.planning.polynomials import evaluate, power_basis, quartic_coefficients, quintic_coefficients
from hybrid_planner_ros.planning.types import IRP, CheckCounts, FrenetState, PlanResult, Predictions

__all__ = [
    "IRP",
    "Candidates",
    "CheckCounts",
    "Costs",
    "Feasibility",
    "FrenetState",
    "GGShape",
    "PathKinematics",
    "PlanResult",
    "PlannerConfig",
    "PlannerTables",
    "Predictions",
    "SamplingPlanner",
    "braking_trajectory",
    "candidate_costs",
    "check_feasibility",
    "end_offsets",
    "end_speeds",
    "evaluate",
    "frenet_kinematics",
    "generate_candidates",
    "load_planner_config",
    "opponents_at",
    "plan",
    "power_basis",
    "quartic_coefficients",
    "quintic_coefficients",
]
