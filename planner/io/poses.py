"""Poses as the files write them: native `{xyz, rpy | quat}` mappings and ROS `geometry_msgs/Pose`.

The one reader of each form; scenes, goals, constraints, DH tables and MoveIt messages all
call these, so a pose is written, checked and reported the same way everywhere.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from planner.errors import InvalidValue
from planner.io.yamlio import check_keys, mapping, numbers
from planner.model.spatial import pose_from_xyz_quat, pose_from_xyz_rpy

POSE_KEYS = {"xyz", "rpy", "quat"}


def read_pose(d: Any, where: str) -> np.ndarray:
    """A pose `{xyz: [x, y, z], rpy: [r, p, y]}` or `{xyz, quat: [x, y, z, w]}` -> T (4, 4).

    Missing parts are zero (identity rotation); None is the identity transform.
    """
    if d is None:
        return np.eye(4)
    check_keys(d, POSE_KEYS, where)
    xyz = numbers(d.get("xyz", [0, 0, 0]), 3, f"{where}.xyz")
    if "rpy" in d and "quat" in d:
        raise InvalidValue(where, "give either rpy or quat, not both")
    if "quat" in d:
        return pose_from_xyz_quat(xyz, numbers(d["quat"], 4, f"{where}.quat"))
    return pose_from_xyz_rpy(xyz, numbers(d.get("rpy", [0, 0, 0]), 3, f"{where}.rpy"))


def read_ros_pose(d: Mapping[str, Any] | None, where: str) -> np.ndarray:
    """A `geometry_msgs/Pose` mapping (position, orientation as lists or x/y/z/w) -> T (4, 4)."""
    if d is None:
        return np.eye(4)
    d = mapping(d, where)
    check_keys(d, {"position", "orientation"}, where)
    p = d.get("position", [0, 0, 0])
    o = d.get("orientation", [0, 0, 0, 1])
    if isinstance(p, Mapping):
        check_keys(p, {"x", "y", "z"}, f"{where}.position")
        p = [p.get("x", 0), p.get("y", 0), p.get("z", 0)]
    if isinstance(o, Mapping):
        check_keys(o, {"x", "y", "z", "w"}, f"{where}.orientation")
        o = [o.get("x", 0), o.get("y", 0), o.get("z", 0), o.get("w", 1)]
    return pose_from_xyz_quat(
        numbers(p, 3, f"{where}.position"), numbers(o, 4, f"{where}.orientation")
    )


__all__ = ["POSE_KEYS", "read_pose", "read_ros_pose"]
