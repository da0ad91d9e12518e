"""One parameter model: what a setting means lives on the core dataclass field, its value in config/<node>.yaml.

A settings dataclass declares each field with ``setting(description, unit, low, high, choices)`` and no
default. The values come from the node's parameter file (``config/<node>.yaml``, ROS 2 layout
``<node>: ros__parameters: {section: {...}}``), which is the only place a default is written. The same
file feeds the rclpy node (``nodes.common.declare_settings`` turns the metadata into descriptors with
ranges), the command lines and the evaluation (``load_section``). ``build`` checks types and ranges the
same way for a YAML file, a start-up override and a live ``ros2 param set``, then the dataclass's own
``__post_init__`` checks what spans several fields.
"""

from __future__ import annotations

import math
import typing
from dataclasses import MISSING, dataclass, field, fields, replace
from enum import Enum
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping

import yaml

from hybrid_planner_ros.errors import ConfigError
from hybrid_planner_ros.paths import config_dir


@dataclass(frozen=True)
class Setting:
    """What a field means: description, unit ('' for none), inclusive range, allowed strings, read-only."""

    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = False

    def text(self) -> str:
        return f"{self.description} [{self.unit}]" if self.unit else self.description


def setting(
    description: str, unit: str = "", low: float | None = None, high: float | None = None, choices: tuple[str, ...] = (), read_only: bool = False
):
    """A dataclass field without a default, carrying its Setting (module doc)."""
    return field(metadata={"setting": Setting(description, unit, low, high, tuple(choices), read_only)})


@dataclass(frozen=True)
class ParamSpec:
    """One parameter of a node: dotted ``name``, value ``kind`` (bool, int, float, str), ``default`` from
    the node's YAML and its Setting."""

    name: str
    kind: type
    default: Any
    setting: Setting

    def parse(self, value: Any, source: str) -> Any:
        """``value`` as ``kind`` within the range; ConfigError naming ``source`` and the parameter otherwise."""
        where = f"{source}: {self.name}"
        if self.kind is bool:
            if not isinstance(value, bool):
                raise ConfigError(f"{where} must be true or false, got {value!r}")
            return value
        if self.kind is str:
            if not isinstance(value, str):
                raise ConfigError(f"{where} must be a string, got {value!r}")
            if self.setting.choices and value not in self.setting.choices:
                raise ConfigError(f"{where} must be one of {list(self.setting.choices)}, got {value!r}")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where} must be a number, got {value!r}")
        if self.kind is int:
            if not isinstance(value, int):
                raise ConfigError(f"{where} must be an integer, got {value!r}")
        else:
            value = float(value)
            if not math.isfinite(value):
                raise ConfigError(f"{where} must be finite, got {value!r}")
        low, high = self.setting.low, self.setting.high
        if (low is not None and value < low) or (high is not None and value > high):
            raise ConfigError(f"{where} must be in [{low:g}, {high:g}]{' ' + self.setting.unit if self.setting.unit else ''}, got {value!r}")
        return value


def _field_kind(hint: Any) -> type:
    if isinstance(hint, type) and issubclass(hint, Enum):
        return str
    if hint in (bool, int, float, str):
        return hint
    raise TypeError(f"settings field type {hint!r} is not bool, int, float, str or an Enum")


@lru_cache(maxsize=None)
def _fields(cls: type) -> tuple[tuple[str, type, Setting, Any], ...]:
    hints = typing.get_type_hints(cls)
    out = []
    for f in fields(cls):
        if "setting" not in f.metadata:
            continue
        if f.default is not MISSING or f.default_factory is not MISSING:
            raise TypeError(f"{cls.__name__}.{f.name}: a settings field takes its default from config/, not from code")
        out.append((f.name, _field_kind(hints[f.name]), f.metadata["setting"], hints[f.name]))
    return tuple(out)


def specs(cls: type, defaults: Mapping[str, Any], prefix: str = "") -> list[ParamSpec]:
    """The ParamSpecs of ``cls``'s setting fields named ``prefix + field``, defaults from ``defaults``
    (keyed by field name). ConfigError if a default is missing or out of range."""
    out = []
    for name, kind, meta, _ in _fields(cls):
        if name not in defaults:
            raise ConfigError(f"no default for {prefix}{name} in the config file")
        spec = ParamSpec(prefix + name, kind, None, meta)
        out.append(replace(spec, default=spec.parse(defaults[name], "config")))
    return out


def build(cls: type, values: Mapping[str, Any], source: str = "settings"):
    """An instance of ``cls`` from ``values`` (every setting field; unknown keys refused), types and ranges
    checked as ``ParamSpec.parse`` does; the dataclass's own checks raise ConfigError naming ``source``."""
    known = {name for name, *_ in _fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ConfigError(f"{source}: unknown keys {unknown} (known: {sorted(known)})")
    missing = sorted(known - set(values))
    if missing:
        raise ConfigError(f"{source}: missing keys {missing}")
    parsed = {}
    for name, kind, meta, hint in _fields(cls):
        value = ParamSpec(name, kind, None, meta).parse(values[name], source)
        parsed[name] = hint(value) if isinstance(hint, type) and issubclass(hint, Enum) else value
    try:
        return cls(**parsed)
    except (ConfigError, ValueError) as err:
        raise ConfigError(f"{source}: {err}") from None


def check_fields(instance: object, source: str) -> None:
    """Types and ranges of every setting field of ``instance`` (call it from ``__post_init__``, so a direct
    construction is checked like a file); Enum fields are converted from their strings in place."""
    cls: type = type(instance)  # as a plain type: mypy does not take type[object] as the lru_cache's Hashable
    for name, kind, meta, hint in _fields(cls):
        value = getattr(instance, name)
        raw = value.value if isinstance(value, Enum) else value
        if kind is float and isinstance(raw, int) and not isinstance(raw, bool):
            raw = float(raw)
        parsed = ParamSpec(name, kind, None, meta).parse(raw, source)
        object.__setattr__(instance, name, hint(parsed) if isinstance(hint, type) and issubclass(hint, Enum) else parsed)


def values_of(instance: object) -> dict[str, Any]:
    """Field name -> plain value (Enums as their strings) of a settings dataclass instance."""
    cls: type = type(instance)  # as in check_fields
    return {
        name: (getattr(instance, name).value if isinstance(getattr(instance, name), Enum) else getattr(instance, name)) for name, *_ in _fields(cls)
    }


# -- the parameter files ---------------------------------------------------------------------------------


def read_yaml(file: Path, kind: str) -> Any:
    """The parsed YAML document of ``file``; ConfigError naming the file ('<kind> file not found', 'not valid YAML')."""
    try:
        return yaml.safe_load(Path(file).read_text())
    except FileNotFoundError:
        raise ConfigError(f"{file}: {kind} file not found") from None
    except yaml.YAMLError as err:
        raise ConfigError(f"{file}: not valid YAML: {err}") from None


def read_parameter_file(path: str | Path, node: str) -> dict[str, Any]:
    """The ``ros__parameters`` mapping of ``node`` in a ROS 2 parameter file (nested, as written)."""
    file = Path(path)
    document = read_yaml(file, "parameter")
    body = document.get(node) if isinstance(document, dict) else None
    if not isinstance(body, dict) or not isinstance(body.get("ros__parameters"), dict):
        raise ConfigError(f"{file}: expected '{node}: ros__parameters: {{...}}'")
    return body["ros__parameters"]


@lru_cache(maxsize=16)
def _shipped(node: str) -> dict[str, Any]:
    return read_parameter_file(config_dir() / f"{node}.yaml", node)


def node_defaults(node: str) -> dict[str, Any]:
    """The shipped ``config/<node>.yaml`` parameters of ``node`` (nested), a fresh copy."""
    return yaml.safe_load(yaml.safe_dump(_shipped(node)))


def flatten(mapping: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """{'planner': {'horizon_s': 3.0}} -> {'planner.horizon_s': 3.0}."""
    out: dict[str, Any] = {}
    for key, value in mapping.items():
        if isinstance(value, dict):
            out.update(flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


@lru_cache(maxsize=64)
def _load_section(cls: type, node: str, section: str, path: str | None):
    values = dict(node_defaults(node).get(section) or {})
    source = f"config/{node}.yaml [{section}]"
    if path is not None:
        override = read_parameter_file(path, node).get(section) or {}
        if not isinstance(override, dict):
            raise ConfigError(f"{path}: '{section}' must be a mapping")
        values.update(override)
        source = f"{path} [{section}]"
    return build(cls, values, source)


def load_section(cls: type, node: str, section: str, path: str | Path | None = None):
    """``cls`` from section ``section`` of ``node``'s parameters: the shipped config/<node>.yaml, with the
    keys of ``path`` (a parameter file of the same layout, any subset of keys) laid over it. Cached per
    process (the instances are frozen); a file edited while the process runs is not read again."""
    return _load_section(cls, node, section, None if path is None else str(path))
