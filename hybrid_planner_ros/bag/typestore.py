"""A rosbags type store that knows ROS 2 Jazzy's standard messages, hybrid_planner_msgs and the compat interfaces."""

from __future__ import annotations

import os
import sys
from functools import lru_cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

MSG_PACKAGE = "hybrid_planner_msgs"


# Interface packages built from msg_defs/compat/ where the ROS install lacks them (msg_defs/compat/README.md);
# the type store learns the ones Jazzy's store does not know from their .msg files.
COMPAT_PACKAGES = ("ackermann_msgs", "tf2_msgs")


def msg_definition_dir(package: str = MSG_PACKAGE) -> Path:
    """Folder with ``package``'s .msg files: an installed share/ (AMENT_PREFIX_PATH, the venv), else the
    project's own definitions (msg_defs/ for hybrid_planner_msgs, msg_defs/compat/<package>/ for the others)."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p] + [sys.prefix]
    candidates = [Path(p) / "share" / package / "msg" for p in prefixes]
    msg_defs = Path(__file__).resolve().parents[2] / "msg_defs"
    candidates.append(msg_defs / "msg" if package == MSG_PACKAGE else msg_defs / "compat" / package / "msg")
    for path in candidates:
        if path.is_dir() and any(path.glob("*.msg")):
            return path
    raise FileNotFoundError(f"{package} message definitions not found; looked in: " + ", ".join(map(str, candidates)))


@lru_cache(maxsize=1)
def project_typestore() -> Typestore:
    """Jazzy's type store plus every hybrid_planner_msgs/msg/* type, parsed from the .msg files (built once)."""
    return typestore_with({})


SCHEMA_SEPARATOR = "=" * 80


def types_from_ros2msg_schema(name: str, text: str) -> dict:
    """The message types of an MCAP ``ros2msg`` schema: the definition of ``name``, then each dependency
    after a line of 80 '=' and a ``MSG: pkg/Type`` line (the layout rosbag2 and rosbags write)."""
    types: dict = {}
    parts = text.split(SCHEMA_SEPARATOR)
    types.update(get_types_from_msg(parts[0], name))
    for part in parts[1:]:
        lines = part.strip("\n").splitlines()
        if not lines or not lines[0].startswith("MSG: "):
            continue
        dep = lines[0][len("MSG: ") :].strip()
        if "/msg/" not in dep:
            dep = dep.replace("/", "/msg/", 1)
        types.update(get_types_from_msg("\n".join(lines[1:]), dep))
    return types


def typestore_with(extra: dict) -> Typestore:
    """A new type store: Jazzy's types, every hybrid_planner_msgs/msg/* type and the compat types Jazzy's store
    lacks (ackermann_msgs), parsed from the .msg files, and
    ``extra`` (types a bag brings in its own schemas; the known ones win)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for package in (MSG_PACKAGE, *COMPAT_PACKAGES):
        for file in sorted(msg_definition_dir(package).glob("*.msg")):
            name = f"{package}/msg/{file.stem}"
            if name not in store.fielddefs:
                types.update(get_types_from_msg(file.read_text(), name))
    store.register(types)
    store.register({k: v for k, v in extra.items() if k not in store.fielddefs})
    return store
