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

from planner.errors import InvalidValue, MissingKey, quote, warn
from planner.io.poses import read_ros_pose
from planner.io.yamlio import check_keys as _check_keys
from planner.io.yamlio import load_document, name, number, numbers, positive, sequence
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
_ROBOT_STATE_KEYS = {
    "joint_state",
    "multi_dof_joint_state",
    "attached_collision_objects",
    "is_diff",
}
_JOINT_STATE_KEYS = {"header", "name", "position", "velocity", "effort"}
MAX_OBSTACLES = 2000  # a scene with more obstacles is refused (docs/scene-format.md)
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
    dims = [
        positive(v, f"{where}.dimensions")
        for v in numbers(prim.get("dimensions"), None, f"{where}.dimensions")
    ]
    if isinstance(kind, int) and not isinstance(kind, bool):
        kind = {1: "box", 2: "sphere", 3: "cylinder", 4: "cone"}.get(kind, kind)
    need = {"box": 3, "sphere": 1, "cylinder": 2}
    if not isinstance(kind, str) or kind not in need:
        raise InvalidValue(
            where, f"primitive type {quote(kind)} is not supported (box, sphere, cylinder)"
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
    colors = _object_colors(d.get("object_colors"), f"{where}: object_colors")
    objects = sequence(world.get("collision_objects"), f"{where}: world.collision_objects")
    obstacles: list[Obstacle] = []
    groups: dict[str, list[str]] = {}
    for i, obj in enumerate(objects):
        oid, parts = _collision_object(obj, f"{where}: collision_objects[{i}]")
        for part, (shape, T) in zip(_part_names(oid, len(parts)), parts, strict=True):
            obstacles.append(Obstacle(part, shape, T, colors.get(oid)))
            groups.setdefault(oid, []).append(part)
        if len(obstacles) > MAX_OBSTACLES:
            raise InvalidValue(f"{where}: world", f"more than {MAX_OBSTACLES} obstacles")
    allowed = _read_acm(
        d.get("allowed_collision_matrix"), groups, f"{where}: allowed_collision_matrix"
    )
    names, positions = read_joint_state(d.get("robot_state"), f"{where}: robot_state")
    label = name(d["name"], f"{where}: name") if d.get("name") else ""
    return MoveItScene(World(tuple(obstacles), allowed), names, positions, label)


def _part_names(oid: str, n: int) -> list[str]:
    return [oid] if n == 1 else [f"{oid}/{k}" for k in range(n)]


def _object_colors(v: Any, where: str) -> dict[str, tuple[float, float, float, float]]:
    """`object_colors`: id -> RGBA (`moveit_msgs/ObjectColor`)."""
    colors = {}
    for i, c in enumerate(sequence(v, where)):
        cw = f"{where}[{i}]"
        c = _mapping(c, cw)
        _check_keys(c, {"id", "color"}, cw)
        col = _mapping(c.get("color") or {}, f"{cw}.color")
        _check_keys(col, {"r", "g", "b", "a"}, f"{cw}.color")
        rgba = [number(col.get(k, 0.5 if k != "a" else 1), f"{cw}.color.{k}") for k in "rgba"]
        colors[name(c.get("id"), f"{cw}.id")] = tuple(min(max(x, 0.0), 1.0) for x in rgba)
    return colors


def _collision_object(obj: Any, where: str) -> tuple[str, list[tuple[Any, Any]]]:
    """(id, [(shape, T_world_part)]) of a `moveit_msgs/CollisionObject`; no parts if not ADD."""
    obj = _mapping(obj, where)
    _check_keys(obj, _OBJECT_KEYS, where)
    if "id" not in obj:
        raise MissingKey("id", where)
    oid = name(obj["id"], f"{where}.id")
    if obj.get("operation", 0) not in (0, "ADD", "add"):
        return oid, []
    if obj.get("meshes"):
        raise InvalidValue(f"{where} ('{oid}')", "inline meshes are not supported; use primitives")
    T_obj = read_ros_pose(obj.get("pose"), f"{where}.pose")
    prims = sequence(obj.get("primitives"), f"{where}.primitives")
    poses = sequence(obj.get("primitive_poses"), f"{where}.primitive_poses")
    if len(prims) != len(poses):
        raise InvalidValue(f"{where} ('{oid}')", f"{len(prims)} primitives but {len(poses)} poses")
    return oid, [
        (
            read_primitive(prim, f"{where}.primitives[{k}]"),
            T_obj @ read_ros_pose(pose, f"{where}.primitive_poses[{k}]"),
        )
        for k, (prim, pose) in enumerate(zip(prims, poses, strict=True))
    ]


def read_joint_state(rs: Any, where: str) -> tuple[tuple[str, ...], tuple[float, ...]]:
    """(names, positions) of a `moveit_msgs/RobotState`'s joint state (empty when absent)."""
    if not rs:
        return (), ()
    rs = _mapping(rs, where)
    _check_keys(rs, _ROBOT_STATE_KEYS, where)
    if rs.get("attached_collision_objects"):
        warn(f"{where}: attached_collision_objects are not supported: ignored")
    js = _mapping(rs.get("joint_state") or {}, f"{where}.joint_state")
    _check_keys(js, _JOINT_STATE_KEYS, f"{where}.joint_state")
    names = tuple(
        name(n, f"{where}.joint_state.name")
        for n in sequence(js.get("name"), f"{where}.joint_state.name")
    )
    raw = sequence(js.get("position"), f"{where}.joint_state.position")
    positions = tuple(number(v, f"{where}.joint_state.position") for v in raw)
    if len(names) != len(positions):
        raise InvalidValue(
            f"{where}.joint_state", f"{len(names)} names but {len(positions)} positions"
        )
    return names, positions


def _read_acm(acm: Any, groups: Mapping[str, list[str]], where: str) -> frozenset[frozenset[str]]:
    if not acm:
        return frozenset()
    acm = _mapping(acm, where)
    _check_keys(
        acm, {"entry_names", "entry_values", "default_entry_names", "default_entry_values"}, where
    )
    names = [name(n, f"{where}.entry_names") for n in sequence(acm.get("entry_names"), where)]
    rows = sequence(acm.get("entry_values"), f"{where}.entry_values")
    if len(rows) != len(names):
        raise InvalidValue(where, f"{len(names)} entry names but {len(rows)} rows")
    allowed: set[frozenset[str]] = set()
    for i, row in enumerate(rows):
        values = row.get("enabled") if isinstance(row, Mapping) else row
        if (
            not isinstance(values, list)
            or len(values) != len(names)
            or not all(isinstance(v, bool | int) for v in values)
        ):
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
    max_velocity_scaling_factor: float | None = None  # MoveIt: (0, 1], 0 or absent: default
    max_acceleration_scaling_factor: float | None = None
    num_planning_attempts: int = 0  # MoveIt: 0 or 1, one attempt
    unsupported: tuple[str, ...] = ()  # fields given that this library does not honour


def read_motion_plan_request(path: str | os.PathLike) -> MoveItRequest:
    """Read a `moveit_msgs/MotionPlanRequest` YAML file."""
    return load_document(path, _motion_plan_request)


def _motion_plan_request(d: Mapping[str, Any], path: str) -> MoveItRequest:
    where = "motion plan request"
    _check_keys(d, _REQUEST_KEYS, where)
    names, positions = read_joint_state(d.get("start_state"), f"{where}: start_state")
    joint_goals, pose_goals = _goal_constraints(d.get("goal_constraints"), where)
    pc = d.get("path_constraints") or {}
    attempts = d.get("num_planning_attempts")
    if attempts is not None and (isinstance(attempts, bool) or not isinstance(attempts, int)):
        raise InvalidValue(
            f"{where}: num_planning_attempts", f"expected an integer, got {quote(attempts)}"
        )
    allowed_time = _optional_number(d, "allowed_planning_time", where)
    if allowed_time is not None and allowed_time < 0:
        raise InvalidValue(
            f"{where}: allowed_planning_time", f"expected seconds >= 0, got {allowed_time!r}"
        )
    planner_id = d.get("planner_id") or ""
    if not isinstance(planner_id, str):
        raise InvalidValue(
            f"{where}: planner_id", f"expected a planner name, got {quote(planner_id)}"
        )
    return MoveItRequest(
        group=name(d["group_name"], f"{where}: group_name") if d.get("group_name") else None,
        start_names=names,
        start_positions=positions,
        joint_goals=joint_goals,
        pose_goals=pose_goals,
        path_constraints=dict(_mapping(pc, f"{where}: path_constraints")),
        planner_id=planner_id,
        allowed_planning_time=allowed_time or None,
        max_velocity_scaling_factor=_optional_number(d, "max_velocity_scaling_factor", where),
        max_acceleration_scaling_factor=_optional_number(
            d, "max_acceleration_scaling_factor", where
        ),
        num_planning_attempts=attempts or 0,
        unsupported=tuple(
            k
            for k in ("trajectory_constraints", "reference_trajectories", "max_cartesian_speed")
            if d.get(k)
        ),
    )


def _goal_constraints(v: Any, where: str) -> tuple[list[dict[str, float]], list[dict[str, Any]]]:
    """(joint goals, pose goals) of `goal_constraints`, one entry per `Constraints`."""
    joint_goals: list[dict[str, float]] = []
    pose_goals: list[dict[str, Any]] = []
    for i, c in enumerate(sequence(v, f"{where}: goal_constraints")):
        cw = f"{where}: goal_constraints[{i}]"
        c = _mapping(c, cw)
        _check_keys(c, CONSTRAINTS_KEYS, cw)
        jc = sequence(c.get("joint_constraints"), f"{cw}.joint_constraints")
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
                goal[name(j["joint_name"], f"{jw}.joint_name")] = number(
                    j["position"], f"{jw}.position"
                )
            joint_goals.append(goal)
        pcs = sequence(c.get("position_constraints"), f"{cw}.position_constraints")
        ocs = sequence(c.get("orientation_constraints"), f"{cw}.orientation_constraints")
        if pcs or ocs:
            pose_goals.append({"position_constraints": pcs, "orientation_constraints": ocs})
    if not joint_goals and not pose_goals:
        raise InvalidValue(
            where, "goal_constraints holds no joint, position or orientation constraint"
        )
    return joint_goals, pose_goals


def _optional_number(d: Mapping[str, Any], key: str, where: str) -> float | None:
    """`d[key]` as a finite number, or None when absent."""
    return None if d.get(key) is None else number(d[key], f"{where}: {key}")
