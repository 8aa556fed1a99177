"""Importers for MoveIt's `PlanningScene` and `MotionPlanRequest` messages written as YAML.

Field names follow the ROS messages (moveit_msgs, shape_msgs, geometry_msgs,
octomap_msgs). Fields that do not change the geometry or the request (headers, colours,
an attached object's weight and detach posture) are accepted and ignored; a key that is
not a field of the message is an error. Attached collision objects, link padding and
scale, and binary octomaps are read.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.errors import InvalidValue, MissingKey, quote
from planner.io.poses import read_ros_pose
from planner.io.yamlio import check_keys as _check_keys
from planner.io.yamlio import load_document, name, number, numbers, positive, sequence
from planner.io.yamlio import mapping as _mapping
from planner.world.attached import AttachedBody, CollisionPadding
from planner.world.octomap import decode_binary
from planner.world.shapes import Box, Cylinder, Mesh, Octree, Sphere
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
_ATTACHED_KEYS = {"link_name", "object", "touch_links", "detach_posture", "weight"}
_OCTOMAP_WITH_POSE_KEYS = {"header", "origin", "octomap"}
_OCTOMAP_KEYS = {"header", "binary", "id", "resolution", "data"}
_OCTOMAP_IDS = ("OcTree", "ColorOcTree")  # their binary streams are the same
_ADD, _REMOVE, _APPEND, _MOVE = 0, 1, 2, 3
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
class MoveItAttached:
    """An attached collision object as read: its parts' poses are in frame `frame`.

    `frame` is the object's `header.frame_id`: empty or the link itself for poses relative
    to the link; another frame (a link, the world) is resolved against the robot state
    (`planner.io.moveit.problem.attached_bodies`).
    """

    link: str
    frame: str
    bodies: tuple[AttachedBody, ...]  # poses T_frame_part


@dataclass(frozen=True)
class MoveItScene:
    """A planning scene: the world, the robot state it holds, what the robot carries, padding."""

    world: World
    joint_names: tuple[str, ...] = ()
    joint_positions: tuple[float, ...] = ()
    name: str = ""
    attached: tuple[MoveItAttached, ...] = ()
    padding: CollisionPadding = CollisionPadding()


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
    octomap = read_octomap(world.get("octomap"), f"{where}: world.octomap")
    if octomap is not None:
        obstacles.append(octomap)
    allowed = _read_acm(
        d.get("allowed_collision_matrix"), groups, f"{where}: allowed_collision_matrix"
    )
    rw = f"{where}: robot_state"
    names, positions = read_joint_state(d.get("robot_state"), rw)
    attached = read_attached_objects(d.get("robot_state"), rw, colors)
    label = name(d["name"], f"{where}: name") if d.get("name") else ""
    padding = read_link_padding(d, where)
    world_ = World(tuple(obstacles), allowed)
    return MoveItScene(world_, names, positions, label, attached, padding)


def read_link_padding(d: Mapping[str, Any], where: str) -> CollisionPadding:
    """`link_padding` and `link_scale` (`moveit_msgs/LinkPadding`, `LinkScale` lists)."""
    out: dict[str, dict[str, float]] = {}
    for key, field_ in (("link_padding", "padding"), ("link_scale", "scale")):
        values: dict[str, float] = {}
        for i, e in enumerate(sequence(d.get(key), f"{where}: {key}")):
            ew = f"{where}: {key}[{i}]"
            e = _check_keys(e, {"link_name", field_}, ew)
            for k in ("link_name", field_):
                if k not in e:
                    raise MissingKey(k, ew)
            values[name(e["link_name"], f"{ew}.link_name")] = number(e[field_], f"{ew}.{field_}")
        out[key] = values
    padding = {k: v for k, v in out["link_padding"].items() if v != 0}  # MoveIt lists every link
    scale = {k: v for k, v in out["link_scale"].items() if v != 1}
    try:
        return CollisionPadding(0.0, padding, scale)
    except InvalidValue as e:
        raise InvalidValue(f"{where}: {e.where}", e.reason) from None


def read_octomap(v: Any, where: str) -> Obstacle | None:
    """`world.octomap` (`octomap_msgs/OctomapWithPose`, binary) as an octree obstacle `octomap`.

    None when it holds no data (MoveIt sends an empty octomap when there is none).
    """
    if not v:
        return None
    v = _check_keys(v, _OCTOMAP_WITH_POSE_KEYS, where)
    om = _check_keys(v.get("octomap") or {}, _OCTOMAP_KEYS, f"{where}.octomap")
    data = sequence(om.get("data"), f"{where}.octomap.data")
    if not data:
        return None
    ow = f"{where}.octomap"
    if om.get("binary") is not True:
        raise InvalidValue(ow, "only binary octomaps are read (binary: true)")
    if om.get("id", "OcTree") not in _OCTOMAP_IDS:
        raise InvalidValue(ow, f"id {quote(om.get('id'))} is not one of {', '.join(_OCTOMAP_IDS)}")
    if "resolution" not in om:
        raise MissingKey("resolution", ow)
    resolution = positive(om["resolution"], f"{ow}.resolution")
    if not all(isinstance(b, int) and not isinstance(b, bool) and -128 <= b <= 255 for b in data):
        raise InvalidValue(f"{ow}.data", "expected bytes (integers in [-128, 255])")
    raw = bytes(b & 0xFF for b in data)
    centres = decode_binary(raw, resolution, ow)
    if not len(centres):
        return None
    T = read_ros_pose(v.get("origin"), f"{where}.origin")
    return Obstacle("octomap", Octree(centres, resolution, "world.octomap"), T)


def read_attached_objects(
    rs: Any, where: str, colors: Mapping[str, tuple[float, float, float, float]] | None = None
) -> tuple[MoveItAttached, ...]:
    """`attached_collision_objects` of a `moveit_msgs/RobotState` (empty when absent)."""
    if not rs:
        return ()
    rs = _mapping(rs, where)
    out = []
    for i, a in enumerate(sequence(rs.get("attached_collision_objects"), where)):
        aw = f"{where}.attached_collision_objects[{i}]"
        a = _check_keys(a, _ATTACHED_KEYS, aw)
        for k in ("link_name", "object"):
            if k not in a:
                raise MissingKey(k, aw)
        link = name(a["link_name"], f"{aw}.link_name")
        touch = tuple(
            name(t, f"{aw}.touch_links")
            for t in sequence(a.get("touch_links"), f"{aw}.touch_links")
        )
        oid, parts = _collision_object(a["object"], f"{aw}.object", attached=True)
        header = _mapping(_mapping(a["object"], aw).get("header") or {}, f"{aw}.object.header")
        frame = str(header.get("frame_id") or "")
        color = (colors or {}).get(oid)
        bodies = tuple(
            AttachedBody(part, link, shape, T, touch, color)
            for part, (shape, T) in zip(_part_names(oid, len(parts)), parts, strict=True)
        )
        if bodies:
            out.append(MoveItAttached(link, frame, bodies))
    return tuple(out)


def _part_names(oid: str, n: int) -> list[str]:
    return [oid] if n == 1 else [f"{oid}/{k}" for k in range(n)]


def _object_colors(v: Any, where: str) -> dict[str, tuple[float, float, float, float]]:
    """`object_colors`: id -> RGBA (`moveit_msgs/ObjectColor`)."""
    colors: dict[str, tuple[float, float, float, float]] = {}
    for i, c in enumerate(sequence(v, where)):
        cw = f"{where}[{i}]"
        c = _mapping(c, cw)
        _check_keys(c, {"id", "color"}, cw)
        col = _mapping(c.get("color") or {}, f"{cw}.color")
        _check_keys(col, {"r", "g", "b", "a"}, f"{cw}.color")
        rgba = [number(col.get(k, 0.5 if k != "a" else 1), f"{cw}.color.{k}") for k in "rgba"]
        r, g, b, a = (min(max(x, 0.0), 1.0) for x in rgba)
        colors[name(c.get("id"), f"{cw}.id")] = (r, g, b, a)
    return colors


def _operation(v: Any, where: str) -> int:
    """A `CollisionObject.operation`: 0 ADD, 1 REMOVE, 2 APPEND, 3 MOVE (number or name)."""
    ops = {"ADD": _ADD, "REMOVE": _REMOVE, "APPEND": _APPEND, "MOVE": _MOVE}
    if isinstance(v, str) and v.upper() in ops:
        return ops[v.upper()]
    if isinstance(v, int) and not isinstance(v, bool) and v in ops.values():
        return v
    raise InvalidValue(
        f"{where}.operation", f"expected ADD, REMOVE, APPEND or MOVE, got {quote(v)}"
    )


def _collision_object(
    obj: Any, where: str, *, attached: bool = False
) -> tuple[str, list[tuple[Any, Any]]]:
    """(id, [(shape, T_frame_part)]) of a `moveit_msgs/CollisionObject`.

    Only ADD (and, for an attached object, APPEND) brings parts; REMOVE and MOVE none.
    """
    obj = _mapping(obj, where)
    _check_keys(obj, _OBJECT_KEYS, where)
    if "id" not in obj:
        raise MissingKey("id", where)
    oid = name(obj["id"], f"{where}.id")
    op = _operation(obj.get("operation", _ADD), where)
    if not (op == _ADD or (attached and op == _APPEND)):
        return oid, []
    if obj.get("planes"):
        raise InvalidValue(f"{where} ('{oid}')", "planes are not supported: give a thin box")
    T_obj = read_ros_pose(obj.get("pose"), f"{where}.pose")
    parts = []
    for kind, plural, reader in (
        ("primitive", "primitives", read_primitive),
        ("mesh", "meshes", read_mesh),
    ):
        shapes = sequence(obj.get(plural), f"{where}.{plural}")
        poses = sequence(obj.get(f"{kind}_poses"), f"{where}.{kind}_poses")
        if len(shapes) != len(poses):
            n = f"{len(shapes)} {plural} but {len(poses)} poses"
            raise InvalidValue(f"{where} ('{oid}')", n)
        parts += [
            (
                reader(shape, f"{where}.{plural}[{k}]"),
                T_obj @ read_ros_pose(pose, f"{where}.{kind}_poses[{k}]"),
            )
            for k, (shape, pose) in enumerate(zip(shapes, poses, strict=True))
        ]
    return oid, parts


def read_mesh(mesh: Any, where: str) -> Mesh:
    """A `shape_msgs/Mesh`: `triangles` ({vertex_indices: [3]}), `vertices` ({x, y, z} or [3])."""
    mesh = _check_keys(_mapping(mesh, where), {"triangles", "vertices"}, where)
    vertices = []
    for i, v in enumerate(sequence(mesh.get("vertices"), f"{where}.vertices")):
        if isinstance(v, Mapping):
            v = _check_keys(v, {"x", "y", "z"}, f"{where}.vertices[{i}]")
            v = [v.get(k, 0.0) for k in "xyz"]
        vertices.append(numbers(v, 3, f"{where}.vertices[{i}]"))
    triangles = []
    for i, t in enumerate(sequence(mesh.get("triangles"), f"{where}.triangles")):
        if isinstance(t, Mapping):
            t = _check_keys(t, {"vertex_indices"}, f"{where}.triangles[{i}]").get("vertex_indices")
        idx = numbers(t, 3, f"{where}.triangles[{i}]")
        if not np.all(idx == np.round(idx)):
            raise InvalidValue(f"{where}.triangles[{i}]", "vertex indices must be integers")
        triangles.append(idx.astype(np.int64))
    if not vertices or not triangles:
        raise InvalidValue(where, "an inline mesh needs vertices and triangles")
    return Mesh(f"inline mesh {where}", vertices=np.array(vertices), triangles=np.array(triangles))


def read_joint_state(rs: Any, where: str) -> tuple[tuple[str, ...], tuple[float, ...]]:
    """(names, positions) of a `moveit_msgs/RobotState`'s joint state (empty when absent)."""
    if not rs:
        return (), ()
    rs = _mapping(rs, where)
    _check_keys(rs, _ROBOT_STATE_KEYS, where)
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
    attached: tuple[MoveItAttached, ...] = ()  # the start state's attached objects


def read_motion_plan_request(path: str | os.PathLike) -> MoveItRequest:
    """Read a `moveit_msgs/MotionPlanRequest` YAML file."""
    return load_document(path, _motion_plan_request)


def _motion_plan_request(d: Mapping[str, Any], path: str) -> MoveItRequest:
    where = "motion plan request"
    _check_keys(d, _REQUEST_KEYS, where)
    names, positions = read_joint_state(d.get("start_state"), f"{where}: start_state")
    attached = read_attached_objects(d.get("start_state"), f"{where}: start_state")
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
        attached=attached,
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
