"""Readers for the racetrack-database CSV formats, with errors that name the file and the line."""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hybrid_planner_ros.paths import config_dir

FloatArray = NDArray[np.float64]


class TrackFileError(ValueError):
    """A track or race line file is missing or malformed. ``str()`` names the file and, where known, the line."""

    def __init__(self, path: str | Path, message: str, line: int | None = None) -> None:
        self.path = str(path)
        self.line = line
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")


@dataclass(frozen=True)
class Centerline:
    """Closed centre line with track widths, as in racetrack-database ``tracks/<Name>.csv``."""

    x_m: FloatArray
    y_m: FloatArray
    w_right_m: FloatArray
    w_left_m: FloatArray


def _read_rows(path: Path, n_columns: int) -> FloatArray:
    """Read a comma-separated file of ``n_columns`` finite floats per row; '#' lines are comments."""
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise TrackFileError(path, "file not found") from None
    except (OSError, UnicodeDecodeError) as err:
        raise TrackFileError(path, f"cannot read: {err}") from None
    rows = []
    for line_no, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        cells = [c.strip() for c in line.split(",")]
        if len(cells) != n_columns:
            raise TrackFileError(path, f"expected {n_columns} comma-separated values, got {len(cells)}", line_no)
        try:
            values = [float(c) for c in cells]
        except ValueError:
            raise TrackFileError(path, f"not a number in {line!r}", line_no) from None
        if not all(np.isfinite(values)):
            raise TrackFileError(path, f"non-finite value in {line!r}", line_no)
        rows.append(values)
    if len(rows) < 10:
        raise TrackFileError(path, f"a closed track needs at least 10 points, found {len(rows)}")
    return np.asarray(rows, dtype=np.float64)


# Sanity limits of a centre line (the twelve tracks of the racetrack database: 5 m spacing within +-12 %,
# a width at most 1.3 times, or 2.3 m off, the median of its ten neighbours).
MIN_SPACING_M = 1e-3  # a point closer than this to the previous one repeats it
OUTLIER_MIN_M = 10.0  # a point this far (and OUTLIER_SPACINGS spacings) off its neighbours' midpoint
OUTLIER_SPACINGS = 3.0
WIDTH_OUTLIER_RATIO = 3.0  # a width this many times off the median of its ten neighbours ...
WIDTH_OUTLIER_M = 5.0  # ... and this many metres off it
WIDTH_WINDOW = 5  # neighbours on each side for that median


def load_centerline(path: str | Path) -> Centerline:
    """Load ``# x_m,y_m,w_tr_right_m,w_tr_left_m`` rows of a closed centre line. Refused with file:line:
    non-positive widths, a point that repeats the previous one, a point far off the line through its
    neighbours (limits above) and a width far off its neighbours'."""
    path = Path(path)
    data = _read_rows(path, 4)
    bad = np.flatnonzero((data[:, 2] <= 0) | (data[:, 3] <= 0))
    if bad.size:
        raise TrackFileError(path, "track widths must be positive", line=_data_line_number(path, int(bad[0])))
    _check_centerline_shape(path, data)
    return Centerline(x_m=data[:, 0].copy(), y_m=data[:, 1].copy(), w_right_m=data[:, 2].copy(), w_left_m=data[:, 3].copy())


def _check_centerline_shape(path: Path, data: FloatArray) -> None:
    xy = data[:, :2]
    n = len(xy)
    spacing = np.hypot(*(xy - np.roll(xy, 1, axis=0)).T)  # spacing[k]: from point k-1 to point k (closed)
    repeat = np.flatnonzero(spacing < MIN_SPACING_M)
    if repeat.size:
        k = int(repeat[0])
        raise TrackFileError(path, f"the point repeats the previous one ({xy[k, 0]:g}, {xy[k, 1]:g})", line=_data_line_number(path, k))
    median = float(np.median(spacing))
    off = np.hypot(*(xy - 0.5 * (np.roll(xy, 1, axis=0) + np.roll(xy, -1, axis=0))).T)
    limit = max(OUTLIER_MIN_M, OUTLIER_SPACINGS * median)
    if off.max() > limit:
        k = int(np.argmax(off))
        raise TrackFileError(
            path,
            f"the point is {off[k]:.1f} m off the line through its neighbours (points are {median:.1f} m apart; "
            f"limit {limit:.1f} m): a misplaced point?",
            line=_data_line_number(path, k),
        )
    neighbours = (np.arange(n)[:, None] + np.r_[-WIDTH_WINDOW:0, 1 : WIDTH_WINDOW + 1][None, :]) % n
    for column, side in ((2, "right"), (3, "left")):
        width = data[:, column]
        local = np.median(width[neighbours], axis=1)
        wrong = (np.maximum(width / local, local / width) > WIDTH_OUTLIER_RATIO) & (np.abs(width - local) > WIDTH_OUTLIER_M)
        if wrong.any():
            k = int(np.flatnonzero(wrong)[0])
            raise TrackFileError(
                path, f"the {side} width {width[k]:g} m is far off its neighbours' ({local[k]:.2f} m): a typo?", line=_data_line_number(path, k)
            )


def load_raceline(path: str | Path) -> FloatArray:
    """Load ``# x_m,y_m`` rows of a closed race line; returns an (n, 2) array."""
    return _read_rows(Path(path), 2)


def write_raceline_csv(path: str | Path, line: FloatArray, comment: str) -> None:
    """Write an (n, 2) race line as ``# x_m,y_m`` rows, atomically: a temporary file in the same folder is
    renamed over ``path``, so a reader (another process sharing a cache) never sees half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = "\n".join(f"{x:.6f},{y:.6f}" for x, y in line)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as handle:
            handle.write(f"# x_m,y_m\n# {comment}\n{rows}\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _data_line_number(path: Path, data_index: int) -> int:
    """1-based file line of the data row ``data_index`` (comments and blank lines skipped)."""
    count = -1
    for line_no, raw in enumerate(path.read_text().splitlines(), start=1):
        line = raw.strip()
        if line and not line.startswith("#"):
            count += 1
            if count == data_index:
                return line_no
    return line_no


RACELINE_KINDS = ("safe", "tum")


def vendored_track_names() -> list[str]:
    """Names of the tracks shipped under config/tracks/centerlines."""
    return sorted(p.stem for p in (config_dir() / "tracks" / "centerlines").glob("*.csv"))


def vendored_paths(name: str, raceline: str = "safe") -> tuple[Path, Path]:
    """Centre line and race line files of a vendored track; ``raceline`` is 'safe' (ours) or 'tum'."""
    if raceline not in RACELINE_KINDS:
        raise ValueError(f"raceline must be one of {RACELINE_KINDS}, got {raceline!r}")
    tracks = config_dir() / "tracks"
    names = vendored_track_names()
    if name not in names:
        raise TrackFileError(tracks / "centerlines" / f"{name}.csv", f"no vendored track {name!r}; known: {names}")
    return tracks / "centerlines" / f"{name}.csv", tracks / f"racelines_{raceline}" / f"{name}.csv"
