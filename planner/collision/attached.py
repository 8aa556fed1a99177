"""Attached bodies as robot collision geometry: a derived robot that carries them.

`attach(robot, bodies)` returns a copy of the robot whose collision model holds one
geometry per body, on a BODY frame of its own (named after the body) fixed to the body's
link. Everything that reads the robot's collision model then includes the bodies without
a special case: the pairs (`body_pairs`), the coal and python-fcl checkers, the sphere
covers, the point-speed bounds and certificates, the hull distances, IK and goal
sampling, and the independent re-check.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from planner.collision.shapes import coal_shape
from planner.errors import InvalidValue, clip, quote
from planner.model.robot import Robot
from planner.model.spatial import se3
from planner.world.attached import AttachedBody
from planner.world.shapes import Mesh

ATTACHED_RGBA = (0.95, 0.6, 0.15, 1.0)  # attached bodies without a colour of their own


def _known_links(robot: Robot) -> str:
    return clip(", ".join(sorted(robot.link_names)), 400)


def check_link(robot: Robot, link: str, where: str, what: str = "link") -> None:
    """Raise a one-line `InvalidValue` naming `where` unless `link` is a link of `robot`."""
    if link not in robot.link_names:
        raise InvalidValue(
            where,
            f"{what} {quote(link)} is not a link of {robot.name}; links: {_known_links(robot)}",
        )


def attached_object(robot: Robot, body: AttachedBody) -> pin.GeometryObject:
    """The geometry object of `body`: on its link's joint, at T_joint_link @ body.pose."""
    where = f"attached body '{body.name}'"
    check_link(robot, body.link, where)
    for t in body.touch_links:
        check_link(robot, t, where, "touch link")
    fid = robot.model.getFrameId(body.link)
    frame = robot.model.frames[fid]
    placement = frame.placement * se3(body.pose)  # in the joint frame, as Pinocchio keeps it
    geometry = coal_shape(body.shape, where)
    mesh = body.shape if isinstance(body.shape, Mesh) and not body.shape.inline else None
    return pin.GeometryObject(
        body.name,
        frame.parentJoint,
        fid,
        placement,
        geometry,
        mesh.path if mesh else "",
        np.asarray(mesh.scale if mesh else (1.0, 1.0, 1.0), dtype=float),
        False,
        np.asarray(body.color or ATTACHED_RGBA, dtype=float),
    )


def attach(robot: Robot, bodies: Sequence[AttachedBody]) -> Robot:
    """A copy of `robot` carrying `bodies` (the robot itself when there are none).

    Each body may touch its own link and its touch links; every other robot geometry and
    every obstacle is checked against it. Raises `InvalidValue` naming the body for an
    unknown link or touch link, a repeated name, or a name a robot frame already has.
    """
    if not bodies:
        return robot
    names = [b.name for b in bodies]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise InvalidValue(
            "attached bodies", f"names must be unique, repeated: {', '.join(repeated)}"
        )
    objects = [attached_object(robot, b) for b in bodies]
    disabled = [frozenset((b.name, link)) for b in bodies for link in (b.link, *b.touch_links)]
    return robot.with_collision_geometry(objects, disabled, bodies)


def attached_links(robot: Robot) -> dict[int, str]:
    """Collision geometry index -> the link carrying it, for the robot's attached bodies."""
    link_of = {b.name: b.link for b in robot.attached}
    return {i: link_of[robot.geometry_link(i)] for i in sorted(robot.attached_geometry)}


__all__ = ["ATTACHED_RGBA", "attach", "attached_links", "attached_object", "check_link"]
