"""Importers for MoveIt's `PlanningScene` and `MotionPlanRequest` messages written as YAML.

Field names follow the ROS messages (moveit_msgs, shape_msgs, geometry_msgs). Fields
that do not change the geometry or the request (headers, colours, padding of zero)
are accepted and ignored; a key that is not a field of the message is an error.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from planner.errors import InvalidValue, MissingKey
from planner.io.poses import read_ros_pose
from planner.io.yamlio import check_keys as _check_keys
from planner.io.yamlio import load_document, number
from planner.io.yamlio import mapping as _mapping
from planner.world.shapes import Box, Cylinder, Sphere
from planner.world.world import Obstacle, World

_SCENE_KEYS = {
    "name",
    "robot_state",
    "robot_model_name",
    "fixed_frame_transforms",
    "allowed_collision_matrix",
    "link_padding",
    "link_scale",
    "object_colors",
    "world",
    "is_diff",
}
_OBJECT_KEYS = {
    "header",
    "pose",
    "id",
    "type",
    "primitives",
    "primitive_poses",
    "meshes",
    "mesh_poses",
    "planes",
    "plane_poses",
    "subframe_names",
    "subframe_poses",
    "operation",
}
_REQUEST_KEYS = {
    "workspace_parameters",
    "start_state",
    "goal_constraints",
    "path_constraints",
    "trajectory_constraints",
    "reference_trajectories",
    "pipeline_id",
    "planner_id",
    "group_name",
    "num_planning_attempts",
    "allowed_planning_time",
    "max_velocity_scaling_factor",
    "max_acceleration_scaling_factor",
    "cartesian_speed_limited_link",
    "max_cartesian_speed",
}
CONSTRAINTS_KEYS = {
    "name",
    "joint_constraints",
    "position_constraints",
    "orientation_constraints",
    "visibility_constraints",
}


def read_primitive(prim: Mapping[str, Any], where: str):
    """A `shape_msgs/SolidPrimitive` (box, sphere, cylinder) as a shape."""
    prim = _mapping(prim, where)
    _check_keys(prim, {"type", "dimensions"}, where)
    kind = prim.get("type")
    dims = prim.get("dimensions")
    if not isinstance(dims, list) or not all(isinstance(v, int | float) for v in dims):
        raise InvalidValue(where, f"dimensions must be a list of numbers, got {dims!r}")
    kind = {1: "box", 2: "sphere", 3: "cylinder", 4: "cone"}.get(kind, kind)
    need = {"box": 3, "sphere": 1, "cylinder": 2}
    if kind not in need:
        raise InvalidValue(
            where, f"primitive type {kind!r} is not supported (box, sphere, cylinder)"
        )
    if len(dims) != need[kind]:
        raise InvalidValue(where, f"a {kind} needs {need[kind]} dimensions, got {len(dims)}")
    if kind == "box":
        return Box((float(dims[0]), float(dims[1]), float(dims[2])))
    if kind == "sphere":
        return Sphere(float(dims[0]))
    return Cylinder(radius=float(dims[1]), length=float(dims[0]))  # MoveIt: [height, radius]


@dataclass(frozen=True)
class MoveItScene:
    """A planning scene: the world and the robot state it holds."""

    world: World
    joint_names: tuple[str, ...] = ()
    joint_positions: tuple[float, ...] = ()
    name: str = ""


def read_planning_scene(path: str | os.PathLike) -> MoveItScene:
    """Read a `moveit_msgs/PlanningScene` YAML file."""
    return load_document(path, _planning_scene)


def _planning_scene(d: Mapping[str, Any], path: str) -> MoveItScene:
    where = "planning scene"
    _check_keys(d, _SCENE_KEYS, where)
    world = _mapping(d.get("world") or {}, f"{where}: world")
    _check_keys(world, {"collision_objects", "octomap"}, f"{where}: world")
    colors = {}
    for c in d.get("object_colors") or []:
        col = c.get("color", {})
        colors[c.get("id")] = (
            col.get("r", 0.5),
            col.get("g", 0.5),
            col.get("b", 0.5),
            col.get("a", 1),
        )
    obstacles: list[Obstacle] = []
    groups: dict[str, list[str]] = {}
    for i, obj in enumerate(world.get("collision_objects") or []):
        ow = f"{where}: collision_objects[{i}]"
        obj = _mapping(obj, ow)
        _check_keys(obj, _OBJECT_KEYS, ow)
        if "id" not in obj:
            raise MissingKey("id", ow)
        oid = str(obj["id"])
        if obj.get("operation", 0) not in (0, "ADD", "add"):
            continue
        if obj.get("meshes"):
            raise InvalidValue(f"{ow} ('{oid}')", "inline meshes are not supported; use primitives")
        T_obj = read_ros_pose(obj.get("pose"), f"{ow}.pose")
        prims = obj.get("primitives") or []
        poses = obj.get("primitive_poses") or []
        if len(prims) != len(poses):
            raise InvalidValue(f"{ow} ('{oid}')", f"{len(prims)} primitives but {len(poses)} poses")
        for k, (prim, pose) in enumerate(zip(prims, poses, strict=True)):
            name = oid if len(prims) == 1 else f"{oid}/{k}"
            shape = read_primitive(prim, f"{ow}.primitives[{k}]")
            T = T_obj @ read_ros_pose(pose, f"{ow}.primitive_poses[{k}]")
            obstacles.append(Obstacle(name, shape, T, colors.get(oid)))
            groups.setdefault(oid, []).append(name)
    allowed = _read_acm(
        d.get("allowed_collision_matrix"), groups, f"{where}: allowed_collision_matrix"
    )
    names: tuple[str, ...] = ()
    positions: tuple[float, ...] = ()
    rs = d.get("robot_state")
    if rs:
        js = _mapping(rs, f"{where}: robot_state").get("joint_state") or {}
        names = tuple(js.get("name") or ())
        positions = tuple(float(v) for v in js.get("position") or ())
    return MoveItScene(World(tuple(obstacles), allowed), names, positions, str(d.get("name") or ""))


def _read_acm(acm: Any, groups: Mapping[str, list[str]], where: str) -> frozenset[frozenset[str]]:
    if not acm:
        return frozenset()
    acm = _mapping(acm, where)
    _check_keys(
        acm, {"entry_names", "entry_values", "default_entry_names", "default_entry_values"}, where
    )
    names = list(acm.get("entry_names") or [])
    rows = acm.get("entry_values") or []
    if len(rows) != len(names):
        raise InvalidValue(where, f"{len(names)} entry names but {len(rows)} rows")
    allowed: set[frozenset[str]] = set()
    for i, row in enumerate(rows):
        values = row.get("enabled") if isinstance(row, Mapping) else row
        if not isinstance(values, list) or len(values) != len(names):
            raise InvalidValue(where, f"row {i} must hold {len(names)} booleans")
        for j, v in enumerate(values):
            if v and i != j:
                for a in groups.get(names[i], [names[i]]):
                    for b in groups.get(names[j], [names[j]]):
                        allowed.add(frozenset((a, b)))
    return frozenset(allowed)


@dataclass(frozen=True)
class MoveItRequest:
    """A motion plan request: group, start state, goal and path constraints (raw)."""

    group: str | None
    start_names: tuple[str, ...]
    start_positions: tuple[float, ...]
    joint_goals: list[dict[str, float]] = field(default_factory=list)
    pose_goals: list[dict[str, Any]] = field(
        default_factory=list
    )  # position/orientation constraints
    path_constraints: dict[str, Any] = field(default_factory=dict)
    planner_id: str = ""
    allowed_planning_time: float | None = None


def read_motion_plan_request(path: str | os.PathLike) -> MoveItRequest:
    """Read a `moveit_msgs/MotionPlanRequest` YAML file."""
    return load_document(path, _motion_plan_request)


def _motion_plan_request(d: Mapping[str, Any], path: str) -> MoveItRequest:
    where = "motion plan request"
    _check_keys(d, _REQUEST_KEYS, where)
    ss = _mapping(d.get("start_state") or {}, f"{where}: start_state")
    js = _mapping(ss.get("joint_state") or {}, f"{where}: start_state.joint_state")
    names = tuple(str(n) for n in js.get("name") or ())
    positions = tuple(js.get("position") or ())
    if len(names) != len(positions):
        raise InvalidValue(
            f"{where}: start_state.joint_state",
            f"{len(names)} names but {len(positions)} positions",
        )
    joint_goals: list[dict[str, float]] = []
    pose_goals: list[dict[str, Any]] = []
    for i, c in enumerate(d.get("goal_constraints") or []):
        cw = f"{where}: goal_constraints[{i}]"
        c = _mapping(c, cw)
        _check_keys(c, CONSTRAINTS_KEYS, cw)
        jc = c.get("joint_constraints") or []
        if jc:
            goal: dict[str, float] = {}
            for k, j in enumerate(jc):
                jw = f"{cw}.joint_constraints[{k}]"
                j = _mapping(j, jw)
                _check_keys(
                    j,
                    {"joint_name", "position", "tolerance_above", "tolerance_below", "weight"},
                    jw,
                )
                if "joint_name" not in j or "position" not in j:
                    raise MissingKey("joint_name" if "joint_name" not in j else "position", jw)
                goal[str(j["joint_name"])] = number(j["position"], f"{jw}.position")
            joint_goals.append(goal)
        if c.get("position_constraints") or c.get("orientation_constraints"):
            pose_goals.append(
                {
                    "position_constraints": list(c.get("position_constraints") or []),
                    "orientation_constraints": list(c.get("orientation_constraints") or []),
                }
            )
    if not joint_goals and not pose_goals:
        raise InvalidValue(
            where, "goal_constraints holds no joint, position or orientation constraint"
        )
    pc = d.get("path_constraints") or {}
    return MoveItRequest(
        group=str(d["group_name"]) if d.get("group_name") else None,
        start_names=names,
        start_positions=tuple(number(v, f"{where}: start position") for v in positions),
        joint_goals=joint_goals,
        pose_goals=pose_goals,
        path_constraints=dict(_mapping(pc, f"{where}: path_constraints")),
        planner_id=str(d.get("planner_id") or ""),
        allowed_planning_time=(
            float(d["allowed_planning_time"]) if d.get("allowed_planning_time") else None
        ),
    )
