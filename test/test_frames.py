"""The /tf tree: transforms composed through a common ancestor, inverted, and unconnected frames refused."""

import math

import numpy as np
import pytest

from hybrid_planner_ros.frames import FrameTree


def yaw_quaternion(yaw):
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def test_a_pose_goes_up_and_down_the_tree():
    tree = FrameTree()
    tree.set_transform("map", "odom", (100.0, -20.0, 0.0), yaw_quaternion(math.pi / 2))
    tree.set_transform("odom", "ego/base_link", (5.0, 0.0, 0.0), yaw_quaternion(0.3))
    tree.set_transform("map", "opp/base_link", (90.0, -10.0, 0.0), yaw_quaternion(0.0))
    # odom turned by 90 degrees at (100, -20): odom's (5, 0) is map's (100, -15)
    x, y, yaw = tree.lookup("map", "ego/base_link").apply_pose(0.0, 0.0, 0.0)
    assert (x, y, yaw) == pytest.approx((100.0, -15.0, math.pi / 2 + 0.3))
    x, y, yaw = tree.lookup("map", "odom").apply_pose(1.0, 2.0, 0.1)
    assert (x, y, yaw) == pytest.approx((98.0, -19.0, math.pi / 2 + 0.1))
    # between two branches: the ego in the opponent's frame, and back
    there = tree.lookup("opp/base_link", "ego/base_link").apply_pose(0.0, 0.0, 0.0)
    assert there == pytest.approx((10.0, -5.0, math.pi / 2 + 0.3))
    back = tree.lookup("ego/base_link", "opp/base_link").apply_pose(*there)
    assert back == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)


def test_unconnected_frames_and_bad_transforms_are_refused():
    tree = FrameTree()
    tree.set_transform("map", "odom", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 2.0))  # normalised on the way in
    assert np.linalg.norm(tree.parents["odom"][1].rotation) == pytest.approx(1.0)
    assert tree.lookup("map", "gps") is None
    with pytest.raises(ValueError, match="not a rigid transform"):
        tree.set_transform("map", "x", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0))
    tree.set_transform("a", "b", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    tree.set_transform("b", "a", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="loop"):
        tree.lookup("map", "a")
