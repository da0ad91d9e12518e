"""The potential network as numpy arrays, read without torch: all that the online ascent needs of a GameModel.

The ascent (game/inference.py) uses Phi's weights, the feature layout and the normaliser, never torch. Reading
them from the .pt file imports torch, about 1.5 s of CPU at every start of the irp_inference node, so
``load_potential`` keeps a numpy snapshot of them in the project cache,
``track_cache_dir()/potentials/<sha256 of the model file>.npz``:

- the first start with a model file reads it with ``GameModel.load`` (all of its checks) and writes the snapshot;
- later starts read the snapshot, keyed by the file's bytes, so a retrained or edited model never meets a stale one;
- a snapshot that is missing, unreadable or inconsistent is rebuilt from the model file; one that cannot be
  written costs only the next start its torch import.

The snapshot holds the float32 arrays that ``NumpyPotential`` used to extract from the torch model, and the
normaliser as the model file stores it, so theta* is the same bit for bit either way (test_game_model).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.game.features import FeatureLayout, Normaliser
from hybrid_planner_ros.track.cache import track_cache_dir

if TYPE_CHECKING:
    from hybrid_planner_ros.game.model import GameModel

SNAPSHOT_FORMAT = "hybrid_planner_ros.game.PotentialWeights"
SNAPSHOT_VERSION = 1
Float32Array = NDArray[np.float32]


@dataclass(frozen=True, eq=False)
class PotentialWeights:
    """Phi's layers (weights (out, in) and biases (out,), float32, input first), the feature layout and
    normaliser; ``model_file`` and ``sha256`` name the model file it came from ('' / None: built in memory)."""

    layout: FeatureLayout
    normaliser: Normaliser
    weights: tuple[Float32Array, ...]
    biases: tuple[Float32Array, ...]
    model_file: Path | None = None
    sha256: str = ""
    _game_model: list = field(default_factory=list, init=False, repr=False)  # the torch model it came from, or read on demand (torch backend)

    def __post_init__(self) -> None:
        if len(self.weights) != len(self.biases) or not self.weights:
            raise ValueError(f"potential: {len(self.weights)} weight matrices and {len(self.biases)} bias vectors")
        width = self.layout.width
        for k, (w, b) in enumerate(zip(self.weights, self.biases)):
            if w.ndim != 2 or w.shape[1] != width or b.shape != (w.shape[0],):
                raise ValueError(f"potential layer {k}: weight {w.shape} and bias {b.shape} do not follow an input of width {width}")
            if w.dtype != np.float32 or b.dtype != np.float32 or not (np.all(np.isfinite(w)) and np.all(np.isfinite(b))):
                raise ValueError(f"potential layer {k}: weights must be finite float32")
            width = w.shape[0]
        if width != 1:
            raise ValueError(f"potential: the last layer has {width} outputs, 1 expected")

    @classmethod
    def from_model(cls, model: "GameModel", model_file: str | Path | None = None, sha256: str = "") -> "PotentialWeights":
        """The potential of a GameModel as float32 numpy arrays (copies)."""
        from hybrid_planner_ros.game.model import linear_layers

        layers = linear_layers(model.potential)
        weights = tuple(l.weight.detach().cpu().numpy().astype(np.float32).copy() for l in layers)
        biases = tuple(l.bias.detach().cpu().numpy().astype(np.float32).copy() for l in layers)
        potential = cls(model.layout, model.normaliser, weights, biases, Path(model_file) if model_file else None, sha256)
        potential._game_model.append(model)
        return potential

    def game_model(self) -> "GameModel":
        """The torch GameModel it came from, read from the model file once if needed (for the torch backend only)."""
        if not self._game_model:
            if self.model_file is None:
                raise ValueError("this potential has neither a torch model nor a model file")
            from hybrid_planner_ros.game.model import GameModel

            self._game_model.append(GameModel.load(self.model_file))
        return self._game_model[0]

    def save(self, path: str | Path) -> Path:
        """Write the snapshot (.npz) atomically; returns its path."""
        file = Path(path)
        file.parent.mkdir(parents=True, exist_ok=True)
        meta = {"layout": self.layout.to_dict(), "normaliser": self.normaliser.to_dict()}
        arrays: dict[str, Any] = {f"w{k}": w for k, w in enumerate(self.weights)} | {f"b{k}": b for k, b in enumerate(self.biases)}
        header = {"format": SNAPSHOT_FORMAT, "version": SNAPSHOT_VERSION, "sha256": self.sha256, "layers": len(self.weights), "meta": meta}
        tmp = file.with_name(f"{file.name}.{os.getpid()}.tmp")
        with open(tmp, "wb") as f:
            np.savez(f, header=np.array(json.dumps(header)), **arrays)
        os.replace(tmp, file)
        return file

    @classmethod
    def load(cls, path: str | Path, model_file: str | Path | None = None) -> "PotentialWeights":
        """Read a snapshot written by save; ValueError (naming the file) for anything else, FileNotFoundError if absent."""
        file = Path(path)
        try:
            with np.load(file, allow_pickle=False) as data:
                header = json.loads(str(data["header"]))
                if header.get("format") != SNAPSHOT_FORMAT or header.get("version") != SNAPSHOT_VERSION:
                    raise ValueError("not a snapshot of this version")
                layers = int(header["layers"])
                weights = tuple(np.array(data[f"w{k}"]) for k in range(layers))
                biases = tuple(np.array(data[f"b{k}"]) for k in range(layers))
            meta = header["meta"]
            layout, normaliser = FeatureLayout.from_dict(meta["layout"]), Normaliser.from_dict(meta["normaliser"])
            return cls(layout, normaliser, weights, biases, Path(model_file) if model_file else None, str(header["sha256"]))
        except FileNotFoundError:
            raise
        except (OSError, KeyError, TypeError, ValueError, json.JSONDecodeError) as err:
            raise ValueError(f"potential snapshot {file}: unreadable ({type(err).__name__}: {err})") from None


def file_sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def snapshot_path(sha256: str) -> Path:
    return track_cache_dir() / "potentials" / f"{sha256[:32]}.npz"


def load_potential(model_file: str | Path) -> PotentialWeights:
    """The potential of a model file, from its cached snapshot when there is one (module doc).

    FileNotFoundError for a missing model file; ValueError (naming it) for a file GameModel.load refuses."""
    file = Path(model_file)
    if not file.is_file():
        raise FileNotFoundError(f"model file not found: {file}")
    digest = file_sha256(file)
    cached = snapshot_path(digest)
    try:
        potential = PotentialWeights.load(cached, file)
        if potential.sha256 == digest:
            return potential
    except (FileNotFoundError, ValueError):
        pass
    from hybrid_planner_ros.game.model import GameModel

    potential = PotentialWeights.from_model(GameModel.load(file), file, digest)
    try:
        potential.save(cached)
    except OSError:
        pass  # a cache that cannot be written costs the next start the torch import, nothing else
    return potential
