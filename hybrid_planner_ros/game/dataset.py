"""GameDataset: rows of joint states, thetas and penalised progress targets, stored as .npz shards.

A row is one sample of the three agents (features.make_rows builds rows from simulator arrays):

    s_m, d_m, v_mps, heading_err_rad, kappa_1pm, kappa_ahead_1pm   (B, 3) float64, per agent
    theta                                                           (B, 3, 4) float64, THETA_NAMES order
    progress_m                                                      (B, 3) float64, the value targets [m]
    episode                                                         (B,) int64, episode id (-1: unknown)

plus the shard's metadata: format_version (DATASET_VERSION), track name, lap length_m and lookahead_m
(all shards of one dataset must agree on the last three). Files are written with numpy.savez_compressed
and read with allow_pickle=False.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.game.features import N_AGENTS, N_THETA, ROW_AGENT_KEYS, ROW_KEYS, features_from_rows
from hybrid_planner_ros.laps import wrap_gap

FloatArray = NDArray[np.float64]

DATASET_VERSION = 1
# The lap of a dataset joined from several tracks (GameDataset.across_tracks): longer than any gap can be.
ACROSS_TRACKS_LENGTH_M = 1.0e7
# Part k of such a dataset has its episode ids offset by k times this.
EPISODE_STRIDE = 1_000_000


@dataclass(frozen=True)
class GameDataset:
    """Rows (module doc) with the track they come from; arrays are read-only."""

    track: str
    length_m: float
    lookahead_m: float
    rows: Mapping[str, NDArray]

    def __post_init__(self) -> None:
        missing = [k for k in ROW_KEYS if k not in self.rows]
        if missing:
            raise ValueError(f"GameDataset rows lack {missing}")
        if not (np.isfinite(self.length_m) and self.length_m > 0.0):
            raise ValueError(f"GameDataset.length_m must be > 0, got {self.length_m}")
        batch = int(np.asarray(self.rows["s_m"]).shape[0])
        shapes: dict[str, tuple[int, ...]] = {k: (batch, N_AGENTS) for k in ROW_AGENT_KEYS + ("progress_m",)}
        shapes["theta"] = (batch, N_AGENTS, N_THETA)
        shapes["episode"] = (batch,)
        frozen = {}
        for key, shape in shapes.items():
            array = np.array(self.rows[key], dtype=np.int64 if key == "episode" else np.float64)
            if array.shape != shape:
                raise ValueError(f"GameDataset row array {key} must have shape {shape}, got {array.shape}")
            if not np.all(np.isfinite(array)):
                raise ValueError(f"GameDataset row array {key} must be finite")
            array.setflags(write=False)
            frozen[key] = array
        object.__setattr__(self, "rows", frozen)
        object.__setattr__(self, "length_m", float(self.length_m))
        object.__setattr__(self, "lookahead_m", float(self.lookahead_m))

    def __len__(self) -> int:
        return int(self.rows["s_m"].shape[0])

    @property
    def targets_m(self) -> FloatArray:
        """(B, 3) penalised progress of each agent [m]."""
        return self.rows["progress_m"]

    def features(self) -> FloatArray:
        """(B, 30) joint features (features module doc), not normalised."""
        return features_from_rows(self.rows, self.length_m)

    def subset(self, index: NDArray) -> "GameDataset":
        """The rows at ``index`` (integer or boolean array)."""
        return GameDataset(self.track, self.length_m, self.lookahead_m, {k: v[index] for k, v in self.rows.items()})

    def split(self, holdout_fraction: float, seed: int = 0) -> tuple["GameDataset", "GameDataset"]:
        """(train, held_out): whole episodes go to one side when every row has an episode id >= 0, else
        rows are split; ``holdout_fraction`` in (0, 1), numpy Generator seeded with ``seed``."""
        if not 0.0 < holdout_fraction < 1.0:
            raise ValueError(f"holdout_fraction must be in (0, 1), got {holdout_fraction}")
        rng = np.random.default_rng(seed)
        episodes = self.rows["episode"]
        if len(self) and np.all(episodes >= 0) and np.unique(episodes).size >= 2:
            ids = rng.permutation(np.unique(episodes))
            n_held = min(max(1, int(round(holdout_fraction * ids.size))), ids.size - 1)
            held = np.isin(episodes, ids[:n_held])
        else:
            if len(self) < 2:
                raise ValueError("a dataset needs at least 2 rows to split")
            order = rng.permutation(len(self))
            n_held = min(max(1, int(round(holdout_fraction * len(self)))), len(self) - 1)
            held = np.zeros(len(self), dtype=bool)
            held[order[:n_held]] = True
        return self.subset(~held), self.subset(held)

    @classmethod
    def from_rows(cls, rows: Mapping[str, NDArray], track: str, length_m: float, lookahead_m: float = 50.0) -> "GameDataset":
        """A dataset of rows from features.make_rows (same lookahead_m as used there)."""
        return cls(track, length_m, lookahead_m, rows)

    @classmethod
    def concatenate(cls, parts: Sequence["GameDataset"]) -> "GameDataset":
        """One dataset of several shards; they must share track, length_m and lookahead_m."""
        if not parts:
            raise ValueError("concatenate needs at least one dataset")
        first = parts[0]
        for part in parts[1:]:
            if (part.track, part.length_m, part.lookahead_m) != (first.track, first.length_m, first.lookahead_m):
                raise ValueError(
                    f"cannot concatenate shards of ({part.track}, {part.length_m} m, lookahead {part.lookahead_m} m) "
                    f"and ({first.track}, {first.length_m} m, lookahead {first.lookahead_m} m)"
                )
        rows = {k: np.concatenate([p.rows[k] for p in parts], axis=0) for k in ROW_KEYS}
        return cls(first.track, first.length_m, first.lookahead_m, rows)

    @classmethod
    def across_tracks(cls, parts: Sequence["GameDataset"]) -> "GameDataset":
        """One dataset of datasets from several tracks (one lookahead): each row's arc lengths are re-expressed
        around its seat-0 car, s_i' = s_0 + wrap(s_i - s_0) on the part's own lap, on one lap of
        ACROSS_TRACKS_LENGTH_M that no gap wraps on, so every gap feature is the one of its own track (the
        curvatures are stored per row already); episode ids become unique, part k's offset by k
        EPISODE_STRIDE, so a split by episode keeps each episode whole. Track names joined by '+'."""
        if not parts:
            raise ValueError("across_tracks needs at least one dataset")
        if len({p.lookahead_m for p in parts}) > 1:
            raise ValueError(f"datasets of different lookaheads cannot be joined: {sorted({p.lookahead_m for p in parts})} m")
        name = "+".join(dict.fromkeys(p.track for p in parts))
        pieces = []
        for k, part in enumerate(parts):
            episodes = part.rows["episode"]
            if len(part) and (episodes.min() < 0 or episodes.max() >= EPISODE_STRIDE):
                raise ValueError(f"dataset of {part.track}: episode ids must be in [0, {EPISODE_STRIDE}) to be joined")
            s = part.rows["s_m"]
            around = s[:, :1] + wrap_gap(s - s[:, :1], part.length_m)
            rows = {**part.rows, "s_m": around, "episode": episodes + k * EPISODE_STRIDE}
            pieces.append(cls(name, ACROSS_TRACKS_LENGTH_M, part.lookahead_m, rows))
        return cls.concatenate(pieces)

    def save(self, path: str | Path) -> Path:
        """Write the shard as compressed npz (the suffix .npz is added by numpy if missing); returns the path."""
        file = Path(path)
        if file.suffix != ".npz":
            file = file.with_name(file.name + ".npz")
        file.parent.mkdir(parents=True, exist_ok=True)
        # Any: typed as a Mapping, **rows could hold savez's allow_pickle (bool) for mypy; its keys are ROW_KEYS.
        rows: dict[str, Any] = dict(self.rows)
        np.savez_compressed(
            file,
            format_version=np.array(DATASET_VERSION),
            track=np.array(self.track),
            length_m=np.array(self.length_m),
            lookahead_m=np.array(self.lookahead_m),
            **rows,
        )
        return file

    @classmethod
    def load(cls, path: str | Path) -> "GameDataset":
        """Read one shard; FileNotFoundError names a missing file, ValueError a wrong version or content."""
        file = Path(path)
        if not file.is_file():
            raise FileNotFoundError(f"dataset file not found: {file}")
        try:
            with np.load(file, allow_pickle=False) as data:
                content = {k: data[k] for k in data.files}
        except (OSError, ValueError) as err:
            raise ValueError(f"dataset file {file}: not a readable npz ({err})") from None
        version = int(content.get("format_version", -1))
        if version != DATASET_VERSION:
            raise ValueError(f"dataset file {file}: version {DATASET_VERSION} expected, got {version}")
        try:
            return cls(str(content["track"]), float(content["length_m"]), float(content["lookahead_m"]), {k: content[k] for k in ROW_KEYS})
        except KeyError as err:
            raise ValueError(f"dataset file {file}: missing array {err}") from None
        except ValueError as err:
            raise ValueError(f"dataset file {file}: {err}") from None

    @classmethod
    def load_many(cls, paths: Sequence[str | Path]) -> "GameDataset":
        """Read and concatenate several shards."""
        return cls.concatenate([cls.load(p) for p in paths])


# -- a dataset folder (hybrid-train data's output: shard_XXXX.npz files) ------------------------------------


def dataset_shards(folder: str | Path) -> list[Path]:
    """The shard files of a dataset folder (sorted); FileNotFoundError / ValueError with a clear message."""
    path = Path(folder)
    if not path.is_dir():
        raise FileNotFoundError(f"dataset folder not found: {path}")
    shards = sorted(path.glob("shard_*.npz"))
    shards = [p for p in shards if ".tmp" not in p.name]
    if not shards:
        raise ValueError(f"dataset folder {path} holds no shard_*.npz files (run `hybrid-train data` first)")
    return shards


def load_dataset(folder: str | Path) -> GameDataset:
    """All shards of a dataset folder as one GameDataset; several folders separated by commas (one per track,
    e.g. "data/multi/Austin,data/multi/Sakhir") are joined by ``GameDataset.across_tracks``."""
    folders = [part for part in str(folder).split(",") if part]
    if len(folders) > 1:
        return GameDataset.across_tracks([GameDataset.load_many(dataset_shards(f)) for f in folders])
    return GameDataset.load_many(dataset_shards(folder))
