"""The package's layers, read from the source (docs/architecture.md): which way imports go, no circles.

Every ``import`` of a hybrid_planner_ros module counts, at module level or inside a function (a lazy import
is still a dependency), except the ones under ``if TYPE_CHECKING``, which never run. The last test runs
the imports: what a node's process loads at start.
"""

import ast
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO

PACKAGE = REPO / "hybrid_planner_ros"
# Lower layers first; a module may import its own layer and those before it. Top-level modules are shared
# kernels (angles, laps, settings, errors, frames, ...: the lowest layer) unless TOP_LEVEL places them.
LAYERS = ("track", "planning", "game", "sim", "studies", "eval", "bag", "nodes", "tools")
TOP_LEVEL = {"assets": "track", "prediction": "planning", "observation": "planning"}
ROS_FREE = ("track", "planning", "game", "sim", "studies", "eval")  # the core: no rclpy, no messages


def module_name(file: Path) -> str:
    parts = file.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    skipped = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skipped.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    return skipped


def import_graph() -> dict[str, set[str]]:
    """module -> the package's modules it imports (a ``from pkg import name`` of a submodule counts as that one)."""
    modules = {module_name(f): f for f in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, file in modules.items():
        tree = ast.parse(file.read_text())
        skipped = _type_checking_nodes(tree)
        targets = set()
        for node in ast.walk(tree):
            if id(node) in skipped:
                continue
            if isinstance(node, ast.Import):
                targets.update(a.name for a in node.names if a.name.startswith("hybrid_planner_ros"))
            elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("hybrid_planner_ros"):
                for alias in node.names:
                    sub = f"{node.module}.{alias.name}"
                    targets.add(sub if sub in modules else node.module)
        graph[name] = {t for t in targets if t in modules and t != name}
    return graph


def external_imports(file: Path) -> set[str]:
    tree = ast.parse(file.read_text())
    skipped = _type_checking_nodes(tree)
    out = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.Import):
            out.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module.split(".")[0])
    return out


def layer(module: str) -> int:
    parts = module.split(".")
    name = TOP_LEVEL.get(parts[1], parts[1]) if len(parts) > 1 else ""
    return LAYERS.index(name) + 1 if name in LAYERS else 0


def test_imports_go_down_the_layers_only():
    wrong = sorted(f"{a} imports {b}" for a, targets in import_graph().items() for b in targets if layer(b) > layer(a))
    assert not wrong, "\n".join(wrong)


def test_the_game_layer_does_not_import_the_simulator():
    graph = import_graph()
    assert not [
        (a, b)
        for a, targets in graph.items()
        if a.startswith("hybrid_planner_ros.game")
        for b in targets
        if b.startswith(("hybrid_planner_ros.sim", "hybrid_planner_ros.studies", "hybrid_planner_ros.eval"))
    ]


def test_the_core_never_imports_ros():
    wrong = []
    for file in PACKAGE.rglob("*.py"):
        name = module_name(file)
        parts = name.split(".")
        if len(parts) > 1 and (parts[1] in ROS_FREE or layer(name) <= len(ROS_FREE)):
            ros = {m for m in external_imports(file) if m in ("rclpy", "builtin_interfaces", "rcl_interfaces") or m.endswith("_msgs")}
            if ros:
                wrong.append(f"{name}: {sorted(ros)}")
    assert not wrong, wrong


def test_no_circle_of_imports():
    graph = import_graph()
    index, low, stack, on_stack, circles = {}, {}, [], set(), []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not circles, circles


@pytest.mark.parametrize(
    "node, not_loaded",
    [
        ("track_server", ("torch", "numba", "scipy.interpolate", "scipy.ndimage", "hybrid_planner_ros.planning.candidates")),
        ("opponent_prediction", ("torch", "scipy.interpolate", "scipy.ndimage", "hybrid_planner_ros.planning.candidates")),
        ("sampling_planner", ("torch",)),
        ("simulator", ("torch",)),
        ("irp_inference", ("torch",)),
    ],
)
def test_a_node_imports_only_what_it_uses(node, not_loaded):
    """Every process of the graph imports at once on two cores, so each import is start-up time (docs/benchmarks.md,
    "graph"): the game's and the planner's packages load their submodules on first use, and the track builder's
    spline and the prediction's compiled kernels are not needed to convert messages."""
    code = f"import sys, hybrid_planner_ros.nodes.{node}; print(','.join(m for m in {list(not_loaded)!r} if m in sys.modules))"
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert loaded == "", f"{node} imports {loaded}"
