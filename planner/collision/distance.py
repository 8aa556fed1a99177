"""Clearance between the robot and the obstacles on convex hulls: distance and witness points.

GJK on the convex hulls of the link meshes is a lower bound of the mesh distance (a hull
contains its mesh) and far cheaper than mesh distance queries, so it can sit inside a
null-space loop. One Pinocchio call computes every robot-obstacle pair and returns the
closest one; its witness points and link feed the point Jacobian of `planner.kinematics.nullspace`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planner.collision.base import body_pairs
from planner.collision.shapes import geometry_model
from planner.model.robot import Robot
from planner.world.world import World


@dataclass(frozen=True)
class Clearance:
    """The closest robot-obstacle pair at one configuration."""

    distance: float  # [m] between the convex hulls (padded); < 0 when they overlap
    point_robot: np.ndarray  # (3,) witness point on the robot hull, world frame
    point_obstacle: np.ndarray  # (3,) witness point on the obstacle, world frame
    link: str  # the robot link carrying `point_robot`
    obstacle: str
    joint: int  # Pinocchio joint the link moves with (for the point Jacobian)
    normal: np.ndarray  # (3,) unit direction in which moving the robot point increases `distance`


class ClearanceQuery:
    """Robot-obstacle distances on convex hulls of the robot's collision geometry.

    Pairs are the checker's robot-obstacle pairs (`body_pairs`): the world's allowed
    pairs are skipped. Self-distances are not part of this query. Attached bodies are
    robot geometry here too; a mesh's padding (`Robot.geometry_margins`) is subtracted.
    """

    def __init__(self, robot: Robot, world: World):
        self.robot = robot
        self.world = world
        self._pairs = [p for p in body_pairs(robot, world) if p.b_is_obstacle]
        gm = geometry_model(robot, world, self._pairs, convex_hulls=True)
        self.geometry_model = gm
        self.geometry_data = pin.GeometryData(gm)
        self._data = robot.model.createData()

    def __repr__(self) -> str:
        return f"ClearanceQuery(robot={self.robot.name!r}, pairs={len(self._pairs)})"

    @property
    def pair_count(self) -> int:
        """Number of robot-obstacle pairs measured."""
        return len(self._pairs)

    def _clearance(self, k: int) -> Clearance:
        r = self.geometry_data.distanceResults[k]
        p = self._pairs[k]
        g = self.robot.collision_model.geometryObjects[p.a]
        p_robot, p_obstacle = np.array(r.getNearestPoint1()), np.array(r.getNearestPoint2())
        gap = p_robot - p_obstacle
        if r.min_distance > 1e-9:
            normal = gap / np.linalg.norm(gap)
        else:  # touching or overlapping: coal's normal points from the robot body to the obstacle
            normal = -np.array(r.normal)
        return Clearance(
            distance=float(r.min_distance) - float(self.robot.geometry_margins[p.a]),
            point_robot=p_robot,
            point_obstacle=p_obstacle,
            link=p.names[0],
            obstacle=p.names[1],
            joint=int(g.parentJoint),
            normal=normal,
        )

    def nearest(self, q: np.ndarray) -> Clearance | None:
        """The closest pair at `q` (None when there is no obstacle)."""
        if not self._pairs:
            return None
        k = pin.computeDistances(
            self.robot.model,
            self._data,
            self.geometry_model,
            self.geometry_data,
            self.robot.space.q_pin(q),
        )
        return self._clearance(int(k))

    def all(self, q: np.ndarray) -> list[Clearance]:
        """Every pair at `q`, in pair order."""
        if not self._pairs:
            return []
        pin.computeDistances(
            self.robot.model,
            self._data,
            self.geometry_model,
            self.geometry_data,
            self.robot.space.q_pin(q),
        )
        return [self._clearance(k) for k in range(len(self._pairs))]


__all__ = ["Clearance", "ClearanceQuery"]
