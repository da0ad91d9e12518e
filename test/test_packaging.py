"""Packaging: every third-party import of the package and of the tests is declared, in package.xml (a ROS
package as a depend, a Python library by its rosdep key) and in setup.py (install_requires; an import
guarded by ``except ImportError`` in extras_require)."""

import ast
import re
import sys
from importlib.metadata import packages_distributions
from pathlib import Path

from conftest import REPO

# rosdep keys of the Python libraries (rosdistro's rosdep/python.yaml where it has one; else the pip-style key).
ROSDEP_KEYS = {
    "numpy": "python3-numpy",
    "numba": "python3-numba",
    "scipy": "python3-scipy",
    "PyYAML": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "torch": "python3-torch",
    "rosbags": "python3-rosbags-pip",
    "osqp": "python3-osqp-pip",
    "mcap": "python3-mcap-pip",
    "pytest": "python3-pytest",
    "hypothesis": "python3-hypothesis",
    "mcap-ros2-support": "python3-mcap-ros2-support-pip",
    "ray": "python3-ray-pip",
}
OWN = {"hybrid_planner_ros", "conftest"}


def imports(folder: Path) -> tuple[set[str], set[str]]:
    """Top-level modules imported under ``folder``: (required, guarded by an ImportError handler)."""
    required, guarded = set(), set()
    for file in folder.rglob("*.py"):
        tree = ast.parse(file.read_text())
        optional_nodes = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Try) and any(_catches_import_error(h) for h in node.handlers):
                optional_nodes.update(id(n) for stmt in node.body for n in ast.walk(stmt))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name.split(".")[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module.split(".")[0]]
            for name in names:
                if name in sys.stdlib_module_names or name in OWN or name.startswith("test_"):
                    continue
                (guarded if id(node) in optional_nodes else required).add(name)
    return required, guarded - required


def _catches_import_error(handler: ast.ExceptHandler) -> bool:
    kinds = handler.type.elts if isinstance(handler.type, ast.Tuple) else [handler.type]
    return any(isinstance(k, ast.Name) and k.id in ("ImportError", "ModuleNotFoundError") for k in kinds)


def declared_setup() -> tuple[set[str], set[str]]:
    text = (REPO / "setup.py").read_text()
    install = set(re.findall(r'"([^"]+)"', re.search(r"install_requires=\[(.*?)\]", text, re.S).group(1)))
    extras = set(re.findall(r'"([A-Za-z0-9_.-]+)"', re.search(r"extras_require=\{(.*?)\}", text, re.S).group(1)))
    return install, extras


def package_xml_keys() -> dict[str, set[str]]:
    text = (REPO / "package.xml").read_text()
    return {tag: set(re.findall(rf"<{tag}>([^<]+)</{tag}>", text)) for tag in ("depend", "exec_depend", "test_depend")}


def classify(module: str) -> tuple[str, str]:
    """('ros', package) or ('pip', distribution) of an installed module; ('missing', module) if not installed."""
    dists = packages_distributions().get(module)
    from_ros = bool(dists) and any(d.startswith("ros-") for d in dists)
    if module.endswith("_msgs") or module in ("rclpy", "builtin_interfaces", "rcl_interfaces") or from_ros:
        return "ros", module
    if not dists:
        return "missing", module
    return "pip", dists[0]


def undeclared(modules, ros_tags: tuple[str, ...], pip_names: set[str], key_tags: tuple[str, ...]) -> list[str]:
    """What is wrong with the declaration of each of ``modules``: a ROS package must be under one of
    ``ros_tags`` of package.xml, a Python library in ``pip_names`` (setup.py) and its rosdep key under one of
    ``key_tags``; a module that is not installed is reported too."""
    keys = package_xml_keys()
    problems = []
    for module in sorted(modules):
        kind, name = classify(module)
        if kind == "missing":
            problems.append(f"{module} is imported without an ImportError guard but is not installed")
        elif kind == "ros" and not any(name in keys[tag] for tag in ros_tags):
            problems.append(f"ROS package {name} is not in package.xml ({', '.join(ros_tags)})")
        elif kind == "pip" and name not in pip_names:
            problems.append(f"{module} ({name}) is not in setup.py")
        elif kind == "pip" and not any(ROSDEP_KEYS.get(name) in keys[tag] for tag in key_tags):
            problems.append(f"{module} ({name}) has no key in package.xml ({', '.join(key_tags)})")
    return problems


def test_every_import_of_the_package_is_declared_in_package_xml_and_setup_py():
    required, guarded = imports(REPO / "hybrid_planner_ros")
    install, extras = declared_setup()
    assert not undeclared(required, ("depend", "exec_depend"), install, ("exec_depend",))
    for module in sorted(guarded):
        assert module in extras, f"{module} is imported behind an ImportError guard but is not in setup.py's extras_require"


def test_every_import_of_the_tests_is_declared_as_a_test_dependency():
    required, _ = imports(REPO / "test")
    install, extras = declared_setup()
    assert not undeclared(required, ("depend", "exec_depend", "test_depend"), install | extras, ("exec_depend", "test_depend"))


def test_the_game_step_does_not_import_the_simulator():
    """game/ (the guidance engine and its providers) is usable without sim/: a fresh interpreter that imports
    it has loaded no module of the simulator."""
    import subprocess

    code = (
        "import sys, hybrid_planner_ros.game.providers, hybrid_planner_ros.game.guidance; "
        "print(sorted(m for m in sys.modules if m.startswith('hybrid_planner_ros.sim')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True).stdout.strip()
    assert out == "[]", out
