"""Coordinate frames as /tf describes them: a tree of rigid transforms, and poses moved between its frames.

A transform (parent -> child) holds the child frame's origin and orientation in the parent frame:
translation t (3,) and unit quaternion q = (x, y, z, w), so p_parent = R(q) p_child + t. ``FrameTree``
keeps the newest transform of each child (/tf) or its fixed one (/tf_static) and looks a frame up in
another through their common ancestor. The newest transform is used as it is, not interpolated at a
message's stamp: at 20 Hz and racing speeds that is a known approximation, stated where it is used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of quaternions (x, y, z, w)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    )


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v (3,) rotated by the unit quaternion q (x, y, z, w)."""
    u, w = q[:3], q[3]
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


@dataclass(frozen=True)
class Transform:
    """p_parent = R(rotation) p_child + translation; rotation a unit quaternion (x, y, z, w)."""

    translation: np.ndarray
    rotation: np.ndarray

    @staticmethod
    def identity() -> "Transform":
        return Transform(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))

    def compose(self, inner: "Transform") -> "Transform":
        """self * inner: first inner (child -> middle), then self (middle -> parent)."""
        return Transform(rotate(self.rotation, inner.translation) + self.translation, quaternion_multiply(self.rotation, inner.rotation))

    def inverse(self) -> "Transform":
        conjugate = self.rotation * np.array([-1.0, -1.0, -1.0, 1.0])
        return Transform(-rotate(conjugate, self.translation), conjugate)

    def apply_pose(self, x_m: float, y_m: float, yaw_rad: float) -> tuple[float, float, float]:
        """A planar pose (z = 0, heading yaw about z) in the child frame, in the parent frame: position and the
        heading of the rotated forward axis, projected onto the parent's x-y plane."""
        position = rotate(self.rotation, np.array([x_m, y_m, 0.0])) + self.translation
        forward = rotate(self.rotation, np.array([math.cos(yaw_rad), math.sin(yaw_rad), 0.0]))
        return float(position[0]), float(position[1]), math.atan2(forward[1], forward[0])


class FrameTree:
    """The newest transform of each child frame; ``lookup`` walks the tree (module doc)."""

    MAX_DEPTH = 64  # a longer parent chain is a loop in the data, not a robot

    def __init__(self) -> None:
        self.parents: dict[str, tuple[str, Transform]] = {}

    def set_transform(self, parent: str, child: str, translation, rotation) -> None:
        """Store parent -> child; a zero-length quaternion (not a rotation) raises ValueError."""
        q = np.asarray(rotation, dtype=np.float64)
        norm = float(np.linalg.norm(q))
        if not (norm > 1e-9 and np.all(np.isfinite(q)) and np.all(np.isfinite(translation))):
            raise ValueError(f"transform {parent} -> {child} is not a rigid transform")
        self.parents[child] = (parent, Transform(np.asarray(translation, dtype=np.float64), q / norm))

    def _to_root(self, frame: str) -> tuple[str, Transform]:
        """(root, root <- frame) following the parents."""
        total = Transform.identity()
        for _ in range(self.MAX_DEPTH):
            if frame not in self.parents:
                return frame, total
            parent, transform = self.parents[frame]
            total, frame = transform.compose(total), parent
        raise ValueError(f"the frames above {frame!r} form a loop")

    def lookup(self, target: str, source: str) -> Transform | None:
        """target <- source (poses in ``source`` expressed in ``target``), None when the two are not connected."""
        if target == source:
            return Transform.identity()
        root_source, from_source = self._to_root(source)
        root_target, from_target = self._to_root(target)
        if root_source != root_target:
            return None
        return from_target.inverse().compose(from_source)
