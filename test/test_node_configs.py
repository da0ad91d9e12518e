"""Every node parameter is in config/<node>.yaml, with a comment, and the files load as ROS parameter files."""

import re

import pytest
import yaml

from conftest import REPO
from hybrid_planner_ros.nodes import NODE_ENTRY_POINTS

DECLARE = re.compile(r'declare\(\s*self,\s*"\w+",\s*"(\w+)"')  # a call laid out over lines too


# Nodes on the settings model (NodeSettings): their YAML, declared parameters and core values are compared
# by value in test_parameters.py.
SETTINGS_NODES = {"sampling_planner", "irp_inference", "opponent_prediction", "simulator", "track_server"}


@pytest.mark.parametrize("node", sorted(set(NODE_ENTRY_POINTS) - SETTINGS_NODES))
def test_config_file_lists_every_declared_parameter(node):
    source = (REPO / "hybrid_planner_ros" / "nodes" / f"{node}.py").read_text()
    declared = set(DECLARE.findall(source))
    assert declared, f"{node} declares no parameters?"
    path = REPO / "config" / f"{node}.yaml"
    document = yaml.safe_load(path.read_text())
    params = document[node]["ros__parameters"]
    assert set(params) == declared, f"{path}: missing {declared - set(params)}, extra {set(params) - declared}"
    lines = path.read_text().splitlines()
    for name in declared:
        line = next(l for l in lines if l.strip().startswith(f"{name}:"))
        assert "#" in line, f"{path}: {name} has no description"
