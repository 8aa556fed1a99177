"""Padding and scaling of the robot's collision geometry (MoveIt's `link_padding`, `link_scale`).

Every level of checking must agree on the padded robot, so padding is put where each
level already looks:

- primitives grow in the geometry itself, as MoveIt grows them (a box by the padding on
  every side, a sphere's or cylinder's radius by the padding, a cylinder's length by twice
  it): every checker, sphere cover and motion bound then sees the padded shape;
- meshes keep their triangles and get a margin (`Robot.geometry_margins`): the coal checker
  asks for it as a security margin on every pair of the mesh, python-fcl as a distance
  test, the sphere level adds it to the mesh's sphere radii, hull distances subtract it.
  A motion bound needs no change: the padded distance is the mesh distance minus a
  constant, so it shrinks no faster than the mesh distance does.

A scale grows a geometry about its own frame (a primitive's dimensions, a mesh's
vertices), before the padding.
"""

from __future__ import annotations

import coal
import numpy as np

from planner.collision.attached import attached_links, check_link
from planner.collision.shapes import bvh_mesh
from planner.collision.sphere_set import mesh_triangles
from planner.errors import InvalidValue
from planner.model.robot import Robot
from planner.world.attached import CollisionPadding


def _scaled_mesh(geometry: coal.BVHModelBase, scale: float) -> coal.BVHModelBase:
    """A copy of a BVH mesh with its vertices scaled about its frame."""
    V, F = mesh_triangles(geometry)
    return bvh_mesh(V * scale, F, type(geometry))


def grown(geometry: coal.CollisionGeometry, scale: float, padding: float, owner: str):
    """(geometry scaled then padded, margin [m] left to the checkers) of a coal geometry."""
    s, p = float(scale), float(padding)
    if isinstance(geometry, coal.Box):
        return coal.Box(*(2.0 * np.asarray(geometry.halfSide) * s + 2.0 * p)), 0.0
    if isinstance(geometry, coal.Sphere):
        return coal.Sphere(float(geometry.radius) * s + p), 0.0
    if isinstance(geometry, coal.Cylinder):
        r, h = float(geometry.radius), 2.0 * float(geometry.halfLength)
        return coal.Cylinder(r * s + p, h * s + 2.0 * p), 0.0
    if isinstance(geometry, coal.Capsule):  # a segment swept by a ball: exact
        r, h = float(geometry.radius), 2.0 * float(geometry.halfLength)
        return coal.Capsule(r * s + p, h * s), 0.0
    if isinstance(geometry, coal.BVHModelBase):
        return (geometry if s == 1.0 else _scaled_mesh(geometry, s)), p
    if s != 1.0:
        raise InvalidValue(owner, f"cannot scale collision geometry {type(geometry).__name__}")
    return geometry, p  # any other geometry keeps a margin


def pad(robot: Robot, padding: CollisionPadding | None) -> Robot:
    """A copy of `robot` with its links and attached bodies padded and scaled.

    The robot itself when nothing grows. Raises `InvalidValue` for a name that is neither
    a link nor an attached body, and for a robot that was padded already.
    """
    if padding is None or padding.is_zero:
        return robot
    if robot.padding is not None:
        raise InvalidValue("padding", "the robot's geometry is padded already: give it once")
    for name in (*padding.links, *padding.scale):
        check_link(robot, name, "padding", "link or attached body")
    carried = attached_links(robot)
    margins = np.array(robot.geometry_margins, dtype=float)
    replaced = {}
    for i, g in enumerate(robot.collision_model.geometryObjects):
        name, link = robot.geometry_link(i), carried.get(i)
        p, s = padding.padding_of(name, link), padding.scale_of(name, link)
        if p == 0.0 and s == 1.0:
            continue
        obj = g.copy()
        obj.geometry, margin = grown(g.geometry, s, p, f"padding of '{name}'")
        obj.meshScale = np.asarray(g.meshScale, dtype=float) * s
        margins[i] += margin
        replaced[i] = obj
    return robot.with_padding(replaced, margins, padding)


def geometry_report(robot: Robot) -> dict:
    """What the robot's collision geometry holds beyond its URDF, as JSON-ready values.

    `padding` (every link, per-link padding and scale, as asked for) and `attached` (each
    body's name, link and touch links).
    """
    padding = robot.padding if robot.padding is not None else CollisionPadding()
    return {
        **padding.to_dict(),
        "attached": [
            {"name": b.name, "link": b.link, "touch_links": list(b.touch_links)}
            for b in robot.attached
        ],
    }


__all__ = ["geometry_report", "grown", "pad"]
