"""ROS-free game-theoretic module (paper III-B to III-D, after alpha-RACER): strategy theta, IRP, joint
features, value and potential networks, their training, and the online ascent theta* = argmax Phi.

See docs/game.md for the equations, the choices made where the paper is vague, and the file formats.
"""

from hybrid_planner_ros.game.dataset import DATASET_VERSION, GameDataset
from hybrid_planner_ros.game.features import (
    N_AGENTS, ROW_KEYS, FeatureLayout, Normaliser, curvature_at, features_from_rows, joint_features, make_rows)
from hybrid_planner_ros.game.guidance import Guidance, GuidanceConfig, GuidanceEngine, load_guidance_config
from hybrid_planner_ros.game.inference import AscentConfig, NumpyPotential, SolveResult, load_ascent_config, numpy_potential, seat_agents, solve
from hybrid_planner_ros.game.irp import (
    THETA_HIGH, THETA_LOW, THETA_NAMES, THETA_RANGE, AgentState, IRPConfig, IRPPath, Theta, build_irp, clip_bounds,
    irp_grid, lateral_shift, load_irp_config, wrap_gap)
from hybrid_planner_ros.game.model import (
    MODEL_VERSION, POTENTIAL_HIDDEN, VALUE_HIDDEN, GameModel, block_diagonal_potential, mlp)
from hybrid_planner_ros.game.synthetic import synthetic_dataset
from hybrid_planner_ros.game.train import (
    AlphaEstimate, estimate_alpha, loss_reduction_pct, plot_loss, train_potential, train_value, value_theta_gradients)

__all__ = [
    "DATASET_VERSION", "MODEL_VERSION", "N_AGENTS", "POTENTIAL_HIDDEN", "ROW_KEYS", "THETA_HIGH", "THETA_LOW",
    "THETA_NAMES", "THETA_RANGE", "VALUE_HIDDEN", "AgentState", "AlphaEstimate", "AscentConfig", "FeatureLayout",
    "GameDataset", "GameModel", "Guidance", "GuidanceConfig", "GuidanceEngine", "IRPConfig", "IRPPath", "Normaliser", "NumpyPotential", "SolveResult", "Theta",
    "block_diagonal_potential", "build_irp", "clip_bounds", "curvature_at", "estimate_alpha", "features_from_rows",
    "irp_grid", "joint_features", "lateral_shift", "load_ascent_config", "load_guidance_config", "load_irp_config", "loss_reduction_pct", "make_rows", "mlp", "numpy_potential",
    "plot_loss", "seat_agents", "solve", "synthetic_dataset", "train_potential", "train_value",
    "value_theta_gradients", "wrap_gap",
]
