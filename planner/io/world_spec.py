"""The world entries of a native scene: shapes, obstacles, point clouds, attached bodies, padding.

See `docs/scene-format.md`. Each reader checks its keys and names the entry in errors.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from planner.collision.self_filter import DEFAULT_PADDING, self_filter
from planner.errors import InvalidValue, MeshNotFound, MissingKey, quote
from planner.io.pointcloud import read_points, voxelise
from planner.io.poses import read_pose
from planner.io.yamlio import check_keys, mapping, number, numbers, positive, sequence
from planner.io.yamlio import name as read_name
from planner.model.robot import Robot
from planner.world.attached import AttachedBody, CollisionPadding
from planner.world.shapes import Box, Cylinder, Mesh, Octree, Shape, Sphere
from planner.world.world import Obstacle

SHAPE_KINDS = ("box", "sphere", "cylinder", "mesh")
OBSTACLE_KEYS = {"name", *SHAPE_KINDS, "pointcloud", "pose", "color"}
ATTACHED_KEYS = {"name", "link", *SHAPE_KINDS, "pose", "touch_links", "color"}
POINTCLOUD_KEYS = {"path", "resolution", "sensor", "self_filter"}
PADDING_KEYS = {"padding", "link_padding", "link_scale"}


def resolve(path: str, base: str) -> str:
    """`path` (with `~`) relative to the folder `base` unless it is absolute."""
    path = os.path.expanduser(path)
    return path if os.path.isabs(path) else os.path.normpath(os.path.join(base, path))


def read_path(v: Any, where: str) -> str:
    """A file or folder path: a non-empty string."""
    if not isinstance(v, str) or not v:
        raise InvalidValue(where, f"expected a path, got {quote(v)}")
    return v


def _mesh(v: Any, where: str, base: str) -> Mesh:
    if isinstance(v, str):
        v = {"path": v}
    check_keys(v, {"path", "scale"}, f"{where}.mesh")
    if "path" not in v:
        raise MissingKey("path", f"{where}.mesh")
    scale = v.get("scale", [1, 1, 1])
    if isinstance(scale, int | float):
        scale = [scale] * 3
    path = resolve(read_path(v["path"], f"{where}.mesh.path"), base)
    if not os.path.isfile(path):
        raise MeshNotFound(v["path"], where, [path])
    size = numbers(scale, 3, f"{where}.mesh.scale")
    sx, sy, sz = (positive(s, f"{where}.mesh.scale") for s in size)
    return Mesh(path, (sx, sy, sz))


def read_shape(d: Mapping[str, Any], where: str, base: str) -> Shape:
    """The one shape of an entry: `box`, `sphere`, `cylinder` or `mesh`."""
    kinds = [k for k in SHAPE_KINDS if k in d]
    if len(kinds) != 1:
        raise InvalidValue(where, f"needs exactly one shape: {', '.join(SHAPE_KINDS)}")
    kind = kinds[0]
    v = d[kind]
    if kind == "box":
        size = numbers(v, 3, f"{where}.box")
        sx, sy, sz = (positive(s, f"{where}.box") for s in size)
        return Box((sx, sy, sz))
    if kind == "sphere":
        if isinstance(v, Mapping):
            check_keys(v, {"radius"}, f"{where}.sphere")
        r = v.get("radius") if isinstance(v, Mapping) else v
        return Sphere(positive(r, f"{where}.sphere radius"))
    if kind == "cylinder":
        check_keys(v, {"radius", "length"}, f"{where}.cylinder")
        for k in ("radius", "length"):
            if k not in v:
                raise MissingKey(k, f"{where}.cylinder")
        return Cylinder(
            positive(v["radius"], f"{where}.cylinder radius"),
            positive(v["length"], f"{where}.cylinder length"),
        )
    return _mesh(v, where, base)


def read_color(d: Mapping[str, Any], where: str) -> tuple[float, float, float, float] | None:
    """`color`: 3 or 4 numbers in [0, 1] as RGBA, or None when absent."""
    if "color" not in d:
        return None
    c = numbers(d["color"], None, f"{where}.color")
    if len(c) not in (3, 4) or np.any(c < 0) or np.any(c > 1):
        raise InvalidValue(f"{where}.color", "expected 3 or 4 numbers in [0, 1]")
    r, g, b, *alpha = (float(x) for x in c)
    return (r, g, b, alpha[0] if alpha else 1.0)


def _entry_name(d: Any, index: int, what: str, keys: set[str]) -> str:
    where = f"{what}[{index}]"
    check_keys(d, keys, where)
    if "name" not in d:
        raise MissingKey("name", where)
    return read_name(d["name"], f"{where}.name")


def read_obstacle(
    d: Any, index: int, base: str, robot: Robot | None = None, start: np.ndarray | None = None
) -> Obstacle:
    """One entry of `obstacles:`; a point cloud is self-filtered at `start` if a robot is given."""
    name = _entry_name(d, index, "obstacles", OBSTACLE_KEYS)
    where = f"obstacle '{name}'"
    color = read_color(d, where)
    if "pointcloud" in d:
        if any(k in d for k in (*SHAPE_KINDS, "pose")):
            raise InvalidValue(
                where, "a pointcloud has no other shape and no pose (give pointcloud.sensor.pose)"
            )
        cloud = read_pointcloud(d["pointcloud"], f"{where}.pointcloud", base, robot, start)
        return Obstacle(name, cloud, np.eye(4), color)
    shape = read_shape(d, where, base)
    return Obstacle(name, shape, read_pose(d.get("pose"), f"{where}.pose"), color)


def read_pointcloud(
    v: Any, where: str, base: str, robot: Robot | None, start: np.ndarray | None
) -> Octree:
    """`pointcloud: {path, resolution, sensor: {pose}, self_filter}` as occupied voxels.

    The file's points are in the sensor frame (`sensor.pose` is T_world_sensor, default
    the identity). With a robot and a start state, voxels within `self_filter` [m]
    (default 3 cm, also for `true`; `false`: none) of the robot at the start are removed.
    """
    v = check_keys(v, POINTCLOUD_KEYS, where)
    for k in ("path", "resolution"):
        if k not in v:
            raise MissingKey(k, where)
    path = resolve(read_path(v["path"], f"{where}.path"), base)
    resolution = positive(v["resolution"], f"{where}.resolution")
    sensor = check_keys(v.get("sensor") or {}, {"pose"}, f"{where}.sensor")
    T = read_pose(sensor.get("pose"), f"{where}.sensor.pose")
    padding = v.get("self_filter", DEFAULT_PADDING)
    if padding is not False:
        padding = DEFAULT_PADDING if padding is True else number(padding, f"{where}.self_filter")
        if padding < 0:
            raise InvalidValue(f"{where}.self_filter", f"expected >= 0 [m] or false, got {padding}")
    points = read_points(path) @ T[:3, :3].T + T[:3, 3]
    centres = voxelise(points, resolution, os.path.basename(path))
    if padding is not False and robot is not None and start is not None:
        centres = centres[self_filter(robot, start, centres, resolution, padding)]
        if not len(centres):
            raise InvalidValue(where, f"every voxel of '{path}' lies on the robot at the start")
    return Octree(centres, resolution, path)


def read_attached(d: Any, index: int, base: str) -> AttachedBody:
    """One entry of `attached:`: name, link, one shape, pose (T_link_body), touch_links, color."""
    name = _entry_name(d, index, "attached", ATTACHED_KEYS)
    where = f"attached body '{name}'"
    if "link" not in d:
        raise MissingKey("link", where)
    touch = sequence(d.get("touch_links"), f"{where}.touch_links")
    return AttachedBody(
        name,
        read_name(d["link"], f"{where}.link"),
        read_shape(d, where, base),
        read_pose(d.get("pose"), f"{where}.pose"),
        tuple(read_name(t, f"{where}.touch_links") for t in touch),
        read_color(d, where),
    )


def read_padding(d: Mapping[str, Any], where: str = "collision") -> CollisionPadding:
    """`padding` [m] of every link, `link_padding: {link: m}`, `link_scale: {link: factor}`."""
    out: dict[str, dict[str, float]] = {}
    for key in ("link_padding", "link_scale"):
        entries = mapping(d.get(key) or {}, f"{where}.{key}")
        out[key] = {
            read_name(k, f"{where}.{key}"): number(x, f"{where}.{key}.{k}")
            for k, x in entries.items()
        }
    padding = number(d["padding"], f"{where}.padding") if d.get("padding") is not None else 0.0
    try:
        return CollisionPadding(padding, out["link_padding"], out["link_scale"])
    except InvalidValue as e:
        raise InvalidValue(f"{where}: {e.where}", e.reason) from None


__all__ = [
    "ATTACHED_KEYS",
    "OBSTACLE_KEYS",
    "PADDING_KEYS",
    "POINTCLOUD_KEYS",
    "read_attached",
    "read_color",
    "read_obstacle",
    "read_padding",
    "read_pointcloud",
    "read_shape",
    "resolve",
]
