"""Vehicle parameters (frozen dataclass) and their YAML loader."""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

from hybrid_planner_ros.errors import ConfigError
from hybrid_planner_ros.paths import config_dir
from hybrid_planner_ros.settings import read_yaml

__all__ = ["ConfigError", "VehicleParams", "load_vehicle"]


@dataclass(frozen=True)
class VehicleParams:
    """Limits of the car, SI units as in the field names."""

    name: str = "EAV24-like"
    length_m: float = 5.2
    width_m: float = 1.9
    wheelbase_m: float = 3.1
    mass_kg: float = 780.0
    v_max_mps: float = 80.0
    ax_max_mps2: float = 12.0
    ax_min_mps2: float = -18.0
    ay_max_mps2: float = 18.0
    power_w: float = 400000.0
    drag_coeff_kgpm: float = 0.44
    max_curvature_1pm: float = 0.1
    max_steer_rad: float = 0.35
    max_steer_rate_radps: float = 1.0

    def __post_init__(self) -> None:
        positive = [f.name for f in fields(self) if f.name not in ("name", "ax_min_mps2", "drag_coeff_kgpm")]
        for name in positive:
            if not getattr(self, name) > 0:
                raise ConfigError(f"vehicle parameter {name} must be > 0, got {getattr(self, name)}")
        if not self.ax_min_mps2 < 0:
            raise ConfigError(f"vehicle parameter ax_min_mps2 must be < 0, got {self.ax_min_mps2}")
        if self.drag_coeff_kgpm < 0:
            raise ConfigError(f"vehicle parameter drag_coeff_kgpm must be >= 0, got {self.drag_coeff_kgpm}")


DEFAULT_VEHICLE_FILE = "vehicle_eav24.yaml"


def load_vehicle(path: str | Path | None = None) -> VehicleParams:
    """Load vehicle parameters from a YAML file with a top-level ``vehicle:`` mapping.

    ``path`` None loads config/vehicle_eav24.yaml. Unknown keys and non-numeric values raise ConfigError.
    """
    file = Path(path) if path is not None else config_dir() / DEFAULT_VEHICLE_FILE
    document = read_yaml(file, "vehicle")
    if not isinstance(document, dict) or not isinstance(document.get("vehicle"), dict):
        raise ConfigError(f"{file}: expected a top-level 'vehicle:' mapping")
    values = dict(document["vehicle"])
    known = {f.name: f.type for f in fields(VehicleParams)}
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ConfigError(f"{file}: unknown vehicle keys {unknown}")
    for key, value in values.items():
        if key == "name":
            values[key] = str(value)
        elif isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{file}: vehicle.{key} must be a number, got {value!r}")
        else:
            values[key] = float(value)
    try:
        return VehicleParams(**values)
    except ConfigError as err:
        raise ConfigError(f"{file}: {err}") from None
