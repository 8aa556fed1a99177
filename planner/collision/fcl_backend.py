"""Collision checking with python-fcl: the second backend, and the independent re-checker.

Meshes are rebuilt as FCL BVH models from the vertices Pinocchio loaded; the narrow
phase is FCL's own, called pair by pair from Python (about 5x slower than coal).
"""

from __future__ import annotations

import coal
import fcl
import numpy as np
import pinocchio as pin

from planner.collision.base import CollisionChecker
from planner.collision.shapes import coal_shape
from planner.errors import InvalidValue
from planner.model.robot import Robot
from planner.world.world import World


def fcl_geometry(geometry: coal.CollisionGeometry, owner: str) -> fcl.CollisionGeometry:
    """Translate a coal geometry (as Pinocchio loaded it) into an FCL geometry."""
    if isinstance(geometry, coal.BVHModelBase):
        verts = np.asarray(geometry.vertices(), dtype=float)
        tris = np.array(
            [[geometry.tri_indices(i)[k] for k in range(3)] for i in range(geometry.num_tris)],
            dtype=np.int64,
        )
        m = fcl.BVHModel()
        m.beginModel(len(verts), len(tris))
        m.addSubModel(verts, tris)
        m.endModel()
        return m
    if isinstance(geometry, coal.Box):
        return fcl.Box(*(2.0 * np.asarray(geometry.halfSide)))
    if isinstance(geometry, coal.Sphere):
        return fcl.Sphere(float(geometry.radius))
    if isinstance(geometry, coal.Cylinder):
        return fcl.Cylinder(float(geometry.radius), 2.0 * float(geometry.halfLength))
    if isinstance(geometry, coal.Capsule):
        return fcl.Capsule(float(geometry.radius), 2.0 * float(geometry.halfLength))
    raise InvalidValue(owner, f"collision geometry {type(geometry).__name__} is not supported")


def _tf(T: np.ndarray) -> fcl.Transform:
    return fcl.Transform(T[:3, :3], T[:3, 3])


class FclChecker(CollisionChecker):
    """python-fcl collision checking, pair by pair."""

    backend = "python-fcl"

    def __init__(self, robot: Robot, world: World):
        super().__init__(robot, world)
        gm = robot.collision_model
        self._gm = gm
        self._gd = pin.GeometryData(gm)
        self._model = robot.model
        self._data = robot.model.createData()
        self._robot_objects = [
            fcl.CollisionObject(fcl_geometry(g.geometry, f"link geometry '{g.name}'"))
            for g in gm.geometryObjects
        ]
        self._obstacle_objects = [
            fcl.CollisionObject(
                fcl_geometry(coal_shape(o.shape, f"obstacle '{o.name}'"), o.name), _tf(o.pose)
            )
            for o in world.obstacles
        ]
        self._pair_objects = [
            (
                self._robot_objects[p.a],
                self._obstacle_objects[p.b] if p.b_is_obstacle else self._robot_objects[p.b],
            )
            for p in self.pairs
        ]
        self._request = fcl.CollisionRequest()

    def _place(self, q: np.ndarray) -> None:
        pin.forwardKinematics(self._model, self._data, self.robot.q_pin(q))
        pin.updateGeometryPlacements(self._model, self._data, self._gm, self._gd)
        for obj, M in zip(self._robot_objects, self._gd.oMg, strict=True):
            obj.setTransform(fcl.Transform(M.rotation, M.translation))

    def is_valid(self, q: np.ndarray) -> bool:
        """True if `q` is collision-free."""
        self.checks += 1
        self._place(q)
        for o1, o2 in self._pair_objects:
            if fcl.collide(o1, o2, self._request, fcl.CollisionResult()):
                return False
        return True

    def colliding_pairs(self, q: np.ndarray) -> list[tuple[str, str]]:
        """Names of every colliding pair at `q`."""
        self._place(q)
        out = []
        for p, (o1, o2) in zip(self.pairs, self._pair_objects, strict=True):
            if fcl.collide(o1, o2, self._request, fcl.CollisionResult()):
                out.append(p.names)
        return out
