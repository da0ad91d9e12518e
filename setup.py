"""ament_python package hybrid_planner_ros (also a plain pip package: `pip install -e .`)."""

from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "hybrid_planner_ros"
HERE = Path(__file__).parent


def tree(folder: str) -> list[tuple[str, list[str]]]:
    """data_files entries that install every file under ``folder`` to share/<pkg>/<folder>/..."""
    entries = {}
    for path in sorted((HERE / folder).rglob("*")):
        if path.is_file():
            rel = path.relative_to(HERE)
            entries.setdefault(str(Path("share") / PACKAGE / rel.parent), []).append(str(rel))
    return sorted(entries.items())


from hybrid_planner_ros.nodes import NODE_ENTRY_POINTS  # noqa: E402  (a plain dict, no ROS import)

TOOLS = {
    "hybrid-bench": "hybrid_planner_ros.tools.bench:main",
    "hybrid-race": "hybrid_planner_ros.tools.race:main",
    "hybrid-track": "hybrid_planner_ros.tools.track_cli:main",
    "hybrid-bag": "hybrid_planner_ros.tools.bag_cli:main",
    "hybrid-train": "hybrid_planner_ros.tools.train_cli:main",
    "hybrid-eval": "hybrid_planner_ros.tools.eval_cli:main",
}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", ["launch/race.launch.py"]),
    ]
    + tree("config")
    + tree("models"),
    # Every import of the package (test/test_packaging.py); pinned versions in requirements.txt.
    install_requires=["setuptools", "numpy", "numba", "scipy", "PyYAML", "osqp", "torch", "rosbags", "mcap", "matplotlib"],
    # Imported only when asked for, each behind an ImportError that says what to install.
    extras_require={"ray": ["ray"], "progress": ["tqdm"], "bench": ["threadpoolctl"], "test": ["pytest", "hypothesis", "mcap-ros2-support"]},
    zip_safe=True,
    maintainer="hybrid_planner_ros maintainers",
    maintainer_email="maintainers@hybrid-planner-ros.org",
    description="Hybrid sampling-based racing planner with game-theoretic guidance, as ROS 2 nodes.",
    license="Apache-2.0",
    entry_points={"console_scripts": [f"{name} = {target}" for name, target in {**NODE_ENTRY_POINTS, **TOOLS}.items()]},
)
