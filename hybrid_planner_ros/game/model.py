"""Value networks V_i, the potential Phi and the GameModel container (torch, CPU).

    V_i(x)  = c + k * f_i(z),   f_i: MLP width-128-128-64-1, ReLU       (one per agent, i = 0, 1, 2)
    Phi(x)  = 3 c + k * g(z),   g:   MLP width-384-384-192-1, ReLU
    z = (x - mean) / std (Normaliser), c = target_offset_m, k = target_scale_m  [m]

Warm start (alpha-RACER): g is built from the f_i block-diagonally. Layer 1 stacks the three first layers
(each reads all of z), layers 2 and 3 are block-diagonal, the output layer concatenates the three output rows
and sums their biases, so g(z) = sum_i f_i(z) exactly and Phi_0 = sum_i V_i (block_diagonal_potential).

Files: torch.save of {"format", "version", "meta", "values": [state_dict x 3], "potential": state_dict};
"meta" is a JSON-able dict (layout, normaliser, hidden sizes, training info). GameModel.load checks the
format, the version, the input width and every tensor's shape and raises ValueError naming the file;
a missing file raises FileNotFoundError with its path.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Sequence

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from hybrid_planner_ros.game.features import N_AGENTS, FeatureLayout, Normaliser

FloatArray = NDArray[np.float64]

MODEL_FORMAT = "hybrid_planner_ros.game.GameModel"
MODEL_VERSION = 1
VALUE_HIDDEN: tuple[int, ...] = (128, 128, 64)
POTENTIAL_HIDDEN: tuple[int, ...] = tuple(N_AGENTS * h for h in VALUE_HIDDEN)  # (384, 384, 192)


def mlp(in_dim: int, hidden: Sequence[int]) -> nn.Sequential:
    """Linear-ReLU stack in_dim -> hidden... -> 1 (no activation on the output)."""
    layers: list[nn.Module] = []
    width = in_dim
    for h in hidden:
        layers += [nn.Linear(width, h), nn.ReLU()]
        width = h
    layers.append(nn.Linear(width, 1))
    return nn.Sequential(*layers)


def linear_layers(net: nn.Sequential) -> list[nn.Linear]:
    return [m for m in net if isinstance(m, nn.Linear)]


def block_diagonal_potential(values: Sequence[nn.Sequential]) -> nn.Sequential:
    """A potential network whose output is exactly sum_i values[i](z) (module doc), a fresh copy."""
    if len(values) != N_AGENTS:
        raise ValueError(f"need {N_AGENTS} value networks, got {len(values)}")
    layers = [linear_layers(v) for v in values]
    in_dim = layers[0][0].in_features
    potential = mlp(in_dim, [N_AGENTS * l.out_features for l in layers[0][:-1]])
    with torch.no_grad():
        for depth, target in enumerate(linear_layers(potential)):
            weights: list[torch.Tensor] = [lay[depth].weight for lay in layers]
            biases: list[torch.Tensor] = [lay[depth].bias for lay in layers]
            if depth == 0:
                target.weight.copy_(torch.cat(weights, dim=0))
                target.bias.copy_(torch.cat(biases))
            elif depth == len(layers[0]) - 1:
                target.weight.copy_(torch.cat(weights, dim=1))
                target.bias.copy_(torch.stack(biases).sum(dim=0))
            else:
                target.weight.copy_(torch.block_diag(*weights))
                target.bias.copy_(torch.cat(biases))
    return potential


@dataclass(frozen=True, eq=False)
class GameModel:
    """The three value networks, the potential, the feature layout and normaliser, and training info.

    Networks work on normalised features z and normalised outputs (module doc); value_m / potential_m take
    raw features (B, width) as numpy and return metres. ``info`` is a JSON-able dict (training summary).
    """

    layout: FeatureLayout
    normaliser: Normaliser
    values: nn.ModuleList
    potential: nn.Sequential
    info: dict = field(default_factory=dict)
    version: int = MODEL_VERSION

    def __post_init__(self) -> None:
        if self.normaliser.width != self.layout.width:
            raise ValueError(f"normaliser width {self.normaliser.width} != feature width {self.layout.width}")
        if len(self.values) != N_AGENTS:
            raise ValueError(f"GameModel needs {N_AGENTS} value networks, got {len(self.values)}")

    @property
    def width(self) -> int:
        return self.layout.width

    def value_networks(self) -> list[nn.Sequential]:
        """The value networks (mlp stacks) as a list; TypeError for another kind of module."""
        nets = [v for v in self.values if isinstance(v, nn.Sequential)]
        if len(nets) != len(self.values):
            raise TypeError("GameModel.values must hold nn.Sequential value networks")
        return nets

    @classmethod
    def create(
        cls, layout: FeatureLayout = FeatureLayout(), normaliser: Normaliser | None = None, seed: int = 0, info: dict | None = None
    ) -> "GameModel":
        """Randomly initialised value networks (torch.manual_seed(seed)) and their block-diagonal potential."""
        torch.manual_seed(seed)
        nets = [mlp(layout.width, VALUE_HIDDEN) for _ in range(N_AGENTS)]
        norm = normaliser if normaliser is not None else Normaliser.identity(layout.width)
        return cls(layout, norm, nn.ModuleList(nets), block_diagonal_potential(nets), dict(info or {}))

    def with_potential(self, potential: nn.Sequential, info: dict | None = None) -> "GameModel":
        """A copy holding ``potential`` (and ``info`` merged into the training info)."""
        return replace(self, potential=potential, info={**self.info, **(info or {})})

    # -- evaluation --------------------------------------------------------------------------------------
    def normalised_tensor(self, features: FloatArray) -> torch.Tensor:
        return torch.as_tensor(self.normaliser.normalise(features), dtype=torch.float32)

    def value_norm(self, z: torch.Tensor) -> torch.Tensor:
        """(B, 3) normalised value outputs f_i(z)."""
        return torch.cat([v(z) for v in self.values], dim=1)

    def potential_norm(self, z: torch.Tensor) -> torch.Tensor:
        """(B,) normalised potential g(z)."""
        return self.potential(z)[:, 0]

    def value_m(self, features: FloatArray) -> FloatArray:
        """(B, 3) predicted progress V_i [m] of raw features (B, width)."""
        with torch.no_grad():
            out = self.value_norm(self.normalised_tensor(np.atleast_2d(features))).double().numpy()
        return self.normaliser.target_offset_m + self.normaliser.target_scale_m * out

    def potential_m(self, features: FloatArray) -> FloatArray:
        """(B,) potential Phi [m] of raw features (B, width)."""
        with torch.no_grad():
            out = self.potential_norm(self.normalised_tensor(np.atleast_2d(features))).double().numpy()
        return N_AGENTS * self.normaliser.target_offset_m + self.normaliser.target_scale_m * out

    # -- files -------------------------------------------------------------------------------------------
    def metadata(self) -> dict:
        return {
            "layout": self.layout.to_dict(),
            "normaliser": self.normaliser.to_dict(),
            "value_hidden": list(VALUE_HIDDEN),
            "potential_hidden": list(POTENTIAL_HIDDEN),
            "info": self.info,
        }

    def save(self, path: str | Path) -> Path:
        """Write the model file (module doc); returns its path."""
        file = Path(path)
        file.parent.mkdir(parents=True, exist_ok=True)
        torch.save(
            {
                "format": MODEL_FORMAT,
                "version": self.version,
                "meta": self.metadata(),
                "values": [v.state_dict() for v in self.values],
                "potential": self.potential.state_dict(),
            },
            file,
        )
        return file

    @classmethod
    def load(cls, path: str | Path) -> "GameModel":
        """Read a model file written by save (checks in the module doc)."""
        file = Path(path)
        if not file.is_file():
            raise FileNotFoundError(f"model file not found: {file}")
        try:
            blob = torch.load(file, map_location="cpu", weights_only=True)
        except Exception as err:  # torch raises several types for a corrupt or foreign file
            raise ValueError(f"model file {file}: not a readable torch file ({type(err).__name__}: {err})") from None
        if not isinstance(blob, dict) or blob.get("format") != MODEL_FORMAT:
            raise ValueError(f"model file {file}: not a {MODEL_FORMAT} file")
        version = blob.get("version")
        if version != MODEL_VERSION:
            raise ValueError(f"model file {file}: version {MODEL_VERSION} expected, got {version}")
        try:
            meta = blob["meta"]
            layout = FeatureLayout.from_dict(meta["layout"])
            normaliser = Normaliser.from_dict(meta["normaliser"])
            value_states, potential_state = blob["values"], blob["potential"]
        except (KeyError, TypeError, ValueError) as err:
            raise ValueError(f"model file {file}: bad metadata ({err})") from None
        scales: list[FloatArray | float] = [normaliser.feature_mean, normaliser.feature_std, normaliser.target_offset_m, normaliser.target_scale_m]
        if not all(np.all(np.isfinite(v)) for v in scales) or not np.all(np.asarray(normaliser.feature_std) > 0.0):
            raise ValueError(f"model file {file}: the normaliser has non-finite values or a standard deviation <= 0")
        expected = FeatureLayout().width
        stored = value_states[0].get("0.weight") if value_states else None
        width = int(stored.shape[1]) if stored is not None and stored.ndim == 2 else -1
        for got in (width, layout.width, normaliser.width):
            if got != expected:
                raise ValueError(f"model file {file}: input width {expected} expected, got {got}")
        if list(meta.get("value_hidden", [])) != list(VALUE_HIDDEN) or list(meta.get("potential_hidden", [])) != list(POTENTIAL_HIDDEN):
            raise ValueError(
                f"model file {file}: hidden sizes {list(VALUE_HIDDEN)} / {list(POTENTIAL_HIDDEN)} expected, "
                f"got {meta.get('value_hidden')} / {meta.get('potential_hidden')}"
            )
        if len(value_states) != N_AGENTS:
            raise ValueError(f"model file {file}: {N_AGENTS} value networks expected, got {len(value_states)}")
        values = nn.ModuleList([mlp(expected, VALUE_HIDDEN) for _ in range(N_AGENTS)])
        potential = mlp(expected, POTENTIAL_HIDDEN)
        for name, net, state in [(f"value network {i}", v, s) for i, (v, s) in enumerate(zip(values, value_states))] + [
            ("potential network", potential, potential_state)
        ]:
            _load_state(file, name, net, state)
        return cls(layout, normaliser, values, potential, dict(meta.get("info", {})), int(version))


def _load_state(file: Path, name: str, net: nn.Module, state: dict) -> None:
    own = net.state_dict()
    if set(state) != set(own):
        raise ValueError(f"model file {file}: {name} has tensors {sorted(state)}, expected {sorted(own)}")
    for key, tensor in state.items():
        if tuple(tensor.shape) != tuple(own[key].shape):
            raise ValueError(f"model file {file}: {name} tensor {key} has shape {tuple(tensor.shape)}, expected {tuple(own[key].shape)}")
        if not bool(torch.isfinite(tensor).all()):
            raise ValueError(f"model file {file}: {name} tensor {key} has non-finite values (NaN or inf)")
    net.load_state_dict(state)
