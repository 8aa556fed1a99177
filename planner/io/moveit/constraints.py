"""MoveIt `path_constraints` (moveit_msgs/Constraints) as task-space constraints.

- `orientation_constraints`: `OrientationConstraint` with MoveIt's absolute axis
  tolerances (box region), XYZ Euler angles (parameterization 0, MoveIt's default) or a
  rotation vector (1); an axis with tolerance >= pi is free and its row is dropped.
- `position_constraints`: the point `target_point_offset` of `link_name` inside the
  `constraint_region`: a box or a sphere primitive becomes a `PointConstraint` (box or
  ball region in the primitive's axes), a cylinder a `LineConstraint` tube plus a
  `PlaneConstraint` slab along its axis.
- `joint_constraints`: a joint kept within `[position - tolerance_below, position +
  tolerance_above]` (a `FunctionConstraint` with a box region).

Frames (`header.frame_id`) must be fixed in the world: empty, the world frame, or a
robot frame no joint moves (e.g. `panda_link0`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from planner.constraints.base import Constraint
from planner.constraints.function import FunctionConstraint
from planner.constraints.line import LineConstraint
from planner.constraints.orientation import OrientationConstraint
from planner.constraints.plane import PlaneConstraint
from planner.constraints.point import PointConstraint
from planner.constraints.regions import BoxRegion
from planner.errors import InvalidValue, JointNotFound, quote
from planner.io.moveit.messages import CONSTRAINTS_KEYS, read_primitive
from planner.io.poses import read_ros_pose
from planner.io.yamlio import check_keys, mapping, name, number, sequence
from planner.kinematics.kinematics import Kinematics
from planner.model.robot import Robot
from planner.world.shapes import Box, Cylinder, Sphere

_ORIENTATION_KEYS = {
    "header",
    "link_name",
    "orientation",
    "absolute_x_axis_tolerance",
    "absolute_y_axis_tolerance",
    "absolute_z_axis_tolerance",
    "parameterization",
    "weight",
}
_POSITION_KEYS = {"header", "link_name", "target_point_offset", "constraint_region", "weight"}
_JOINT_KEYS = {"joint_name", "position", "tolerance_above", "tolerance_below", "weight"}
_PARAMETERIZATIONS = {0: "xyz_euler", 1: "rotation_vector"}


def vector3(v: Any, where: str) -> np.ndarray:
    """A `geometry_msgs/Vector3` (x/y/z mapping or list) as (3,)."""
    return read_ros_pose({"position": v if v is not None else [0, 0, 0]}, where)[:3, 3]


def fixed_frame_pose(robot: Robot, header: Any, where: str) -> np.ndarray:
    """T_world_frame of a header's frame_id; it must not move with the joints."""
    frame = mapping(header or {}, f"{where}.header").get("frame_id") or ""
    frame = name(frame, f"{where}.header.frame_id") if frame else ""
    if frame in ("", "world", "/world", robot.model.frames[0].name):
        return np.eye(4)
    fid = robot.frame_id(frame.lstrip("/"))
    if robot.model.frames[fid].parentJoint != 0:
        raise InvalidValue(
            f"{where}.header.frame_id", f"'{frame}' moves with the joints; use a fixed frame"
        )
    return Kinematics(robot).frame_pose(robot.space.neutral(), fid)


def _orientation(robot: Robot, d: Any, where: str) -> Constraint:
    d = check_keys(d, _ORIENTATION_KEYS, where)
    if "link_name" not in d:
        raise InvalidValue(where, "needs link_name")
    T = fixed_frame_pose(robot, d.get("header"), where)
    q = read_ros_pose({"orientation": d.get("orientation", [0, 0, 0, 1])}, f"{where}.orientation")
    tol = np.array(
        [number(d.get(f"absolute_{a}_axis_tolerance", 0.0), f"{where} tolerance") for a in "xyz"]
    )
    if np.any(tol < 0) or not np.all(np.isfinite(tol)):
        raise InvalidValue(where, f"axis tolerances must be >= 0, got {tol.tolist()}")
    param = d.get("parameterization", 0)
    if isinstance(param, bool) or not isinstance(param, int) or param not in _PARAMETERIZATIONS:
        raise InvalidValue(
            f"{where}.parameterization",
            f"expected 0 (XYZ Euler angles) or 1 (rotation vector), got {quote(param)}",
        )
    return OrientationConstraint(
        robot,
        name(d["link_name"], f"{where}.link_name"),
        T[:3, :3] @ q[:3, :3],
        axis_tolerances=tol,
        parameterization=_PARAMETERIZATIONS[param],
        name=f"{d['link_name']} orientation",
    )


def _position(robot: Robot, d: Any, where: str) -> list[Constraint]:
    d = check_keys(d, _POSITION_KEYS, where)
    if "link_name" not in d:
        raise InvalidValue(where, "needs link_name")
    link = name(d["link_name"], f"{where}.link_name")
    offset = vector3(d.get("target_point_offset"), f"{where}.target_point_offset")
    rw = f"{where}.constraint_region"
    region = check_keys(
        d.get("constraint_region") or {},
        {"primitives", "primitive_poses", "meshes", "mesh_poses"},
        rw,
    )
    if region.get("meshes"):
        raise InvalidValue(rw, "mesh regions are not supported; use a box, sphere or cylinder")
    prims = sequence(region.get("primitives"), f"{rw}.primitives")
    poses = sequence(region.get("primitive_poses"), f"{rw}.primitive_poses")
    if len(prims) != 1 or len(poses) != 1:
        raise InvalidValue(
            rw, f"needs exactly one primitive and its pose, got {len(prims)} and {len(poses)}"
        )
    shape = read_primitive(prims[0], f"{rw}.primitives[0]")
    T = fixed_frame_pose(robot, d.get("header"), where) @ read_ros_pose(
        poses[0], f"{rw}.primitive_poses[0]"
    )
    label = f"{link} position"
    if isinstance(shape, Box):
        half = 0.5 * np.array(shape.size)
        return [
            PointConstraint(
                robot,
                link,
                T[:3, 3],
                offset=offset,
                lower=-half,
                upper=half,
                R_world_region=T[:3, :3],
                name=label,
            )
        ]
    if isinstance(shape, Sphere):
        return [
            PointConstraint(robot, link, T[:3, 3], offset=offset, radius=shape.radius, name=label)
        ]
    if isinstance(shape, Cylinder):  # axis along the primitive's z
        axis, h = T[:3, 2], shape.length
        return [
            LineConstraint(
                robot,
                link,
                T[:3, 3],
                axis,
                offset=offset,
                radius=shape.radius,
                name=f"{label} (radius)",
            ),
            PlaneConstraint(
                robot,
                link,
                T[:3, 3],
                axis,
                offset=offset,
                bounds=(-h / 2, h / 2),
                name=f"{label} (height)",
            ),
        ]
    raise InvalidValue(rw, f"unsupported primitive {quote(shape)} (box, sphere or cylinder)")


def _joint(robot: Robot, d: Any, where: str) -> Constraint:
    d = check_keys(d, _JOINT_KEYS, where)
    joint = name(d.get("joint_name", ""), f"{where}.joint_name")
    if joint not in robot.joint_names:
        raise JointNotFound(joint, robot.joint_names)
    i = robot.joint_names.index(joint)
    pos = number(d.get("position", 0.0), f"{where}.position")
    below = number(d.get("tolerance_below", 0.0), f"{where}.tolerance_below")
    above = number(d.get("tolerance_above", 0.0), f"{where}.tolerance_above")
    if below < 0 or above < 0:
        raise InvalidValue(where, f"tolerances must be >= 0, got {below!r} and {above!r}")
    lo, hi = pos - below, pos + above
    row = np.zeros((1, robot.dof))
    row[0, i] = 1.0
    return FunctionConstraint(
        robot,
        lambda q: q[i : i + 1],
        lambda q: row,
        1,
        region=BoxRegion(np.array([lo]), np.array([hi])),
        name=f"joint {joint}",
    )


def constraints_from_moveit(robot: Robot, path_constraints: Mapping[str, Any]) -> list[Constraint]:
    """The constraints of a MotionPlanRequest's `path_constraints` (see the module docstring)."""
    where = "path_constraints"
    d = check_keys(path_constraints, CONSTRAINTS_KEYS, where)
    if d.get("visibility_constraints"):
        raise InvalidValue(
            f"{where}.visibility_constraints", "visibility constraints are not supported"
        )
    out: list[Constraint] = []
    for i, oc in enumerate(sequence(d.get("orientation_constraints"), where)):
        out.append(_orientation(robot, oc, f"{where}.orientation_constraints[{i}]"))
    for i, pc in enumerate(sequence(d.get("position_constraints"), where)):
        out += _position(robot, pc, f"{where}.position_constraints[{i}]")
    for i, jc in enumerate(sequence(d.get("joint_constraints"), where)):
        out.append(_joint(robot, jc, f"{where}.joint_constraints[{i}]"))
    return out
