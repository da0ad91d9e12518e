"""ROS-free game-theoretic module (paper III-B to III-D, after alpha-RACER): strategy theta, IRP, joint
features, value and potential networks, their training, and the online ascent theta* = argmax Phi.

See docs/game.md for the equations, the choices made where the paper is vague, and the file formats.

The names below load their submodule on first use (PEP 562), so that importing one light submodule
(``game.irp`` for AgentState, as every node's message conversions do) does not import torch: that took
about 2.5 s of every node's start-up.
"""

from hybrid_planner_ros.lazy import lazy_exports

_EXPORTS = {
    "dataset": ("DATASET_VERSION", "GameDataset"),
    "features": ("N_AGENTS", "ROW_KEYS", "FeatureLayout", "Normaliser", "curvature_at", "features_from_rows", "joint_features", "make_rows"),
    "guidance": ("Guidance", "GuidanceConfig", "GuidanceEngine", "load_guidance_config"),
    "inference": ("AscentConfig", "NumpyPotential", "SolveResult", "check_model", "load_ascent_config", "numpy_potential", "seat_agents", "solve"),
    "irp": (
        "THETA_HIGH",
        "THETA_LOW",
        "THETA_NAMES",
        "THETA_RANGE",
        "AgentState",
        "IRPConfig",
        "IRPPath",
        "Theta",
        "build_irp",
        "clip_bounds",
        "irp_grid",
        "lateral_shift",
        "load_irp_config",
        "wrap_gap",
    ),
    "model": ("MODEL_VERSION", "POTENTIAL_HIDDEN", "VALUE_HIDDEN", "GameModel", "block_diagonal_potential", "mlp"),
    "potential": ("PotentialWeights", "load_potential"),
    "synthetic": ("synthetic_dataset",),
    "train": ("AlphaEstimate", "estimate_alpha", "loss_reduction_pct", "plot_loss", "train_potential", "train_value", "value_theta_gradients"),
}

__all__ = sorted(name for names in _EXPORTS.values() for name in names)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
