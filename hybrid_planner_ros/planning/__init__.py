"""ROS-free core of the Frenet sampling planner (Werling primitives, soft checks, J_perf + w_strat J_strat).

The names below load their submodule on first use (PEP 562), as in hybrid_planner_ros.game: the message
conversions every node imports need only ``planning.types``, and importing the whole planner (numba, scipy's
ndimage) cost every node that does not plan (the track server, the prediction) start-up time.
"""

from hybrid_planner_ros.lazy import lazy_exports
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from hybrid_planner_ros.planning.candidates import Candidates, PlannerTables, end_offsets, end_speeds, generate_candidates
    from hybrid_planner_ros.planning.config import GGShape, PlannerConfig, load_planner_config
    from hybrid_planner_ros.planning.cost import Costs, candidate_costs, opponents_at
    from hybrid_planner_ros.planning.feasibility import Feasibility, check_feasibility
    from hybrid_planner_ros.planning.kinematics import PathKinematics, frenet_kinematics
    from hybrid_planner_ros.planning.planner import SamplingPlanner, braking_trajectory, plan
    from hybrid_planner_ros.planning.polynomials import evaluate, power_basis, quartic_coefficients, quintic_coefficients
    from hybrid_planner_ros.planning.types import IRP, CheckCounts, FrenetState, PlanResult, Predictions

_EXPORTS = {
    "candidates": ("Candidates", "PlannerTables", "end_offsets", "end_speeds", "generate_candidates"),
    "config": ("GGShape", "PlannerConfig", "load_planner_config"),
    "cost": ("Costs", "candidate_costs", "opponents_at"),
    "feasibility": ("Feasibility", "check_feasibility"),
    "kinematics": ("PathKinematics", "frenet_kinematics"),
    "planner": ("SamplingPlanner", "braking_trajectory", "plan"),
    "polynomials": ("evaluate", "power_basis", "quartic_coefficients", "quintic_coefficients"),
    "types": ("IRP", "CheckCounts", "FrenetState", "PlanResult", "Predictions"),
}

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

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
