"""Collision checking with python-fcl: the second backend, and the independent re-checker.

Meshes are rebuilt as FCL BVH models from the vertices Pinocchio loaded, octrees by
python-fcl's octomap from the same voxels; the narrow phase is FCL's own, called pair by
pair from Python (about 5x slower than coal). Mesh padding is a distance test.
"""

from __future__ import annotations

import coal
import fcl
import numpy as np
import pinocchio as pin

from planner.collision.base import CollisionChecker, body_pairs
from planner.collision.shapes import coal_shape, local_box
from planner.collision.sphere_set import mesh_triangles
from planner.errors import InvalidValue
from planner.model.robot import Robot
from planner.world.octomap import encode_binary
from planner.world.shapes import Octree
from planner.world.world import Obstacle, World


def fcl_geometry(geometry: coal.CollisionGeometry, owner: str) -> fcl.CollisionGeometry:
    """Translate a coal geometry (as Pinocchio loaded it) into an FCL geometry."""
    if isinstance(geometry, coal.BVHModelBase):
        verts, tris = mesh_triangles(geometry)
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


def fcl_obstacle(o: Obstacle) -> fcl.CollisionGeometry:
    """An obstacle as FCL geometry: an octree from the same voxels, else via coal's geometry.

    The octree is built by octomap inside python-fcl from octomap's binary stream of the
    obstacle's voxel centres: the same occupancy as coal's, an independent narrow phase.
    """
    if isinstance(o.shape, Octree):
        data = encode_binary(o.shape.centres, o.shape.resolution)
        return fcl.OcTree(o.shape.resolution, np.frombuffer(data, dtype=np.int8).tolist())
    return fcl_geometry(coal_shape(o.shape, f"obstacle '{o.name}'"), o.name)


def _grown_box(
    geometry: coal.CollisionGeometry, margin: float
) -> tuple[fcl.CollisionObject, np.ndarray]:
    """(a box containing the geometry grown by `margin`, its centre in the geometry's frame)."""
    lo, hi = local_box(geometry)
    return fcl.CollisionObject(fcl.Box(*(hi - lo + 2.0 * margin))), 0.5 * (lo + hi)


class FclChecker(CollisionChecker):
    """python-fcl collision checking, pair by pair."""

    backend = "python-fcl"

    def __init__(self, robot: Robot, world: World):
        # every pair, those proven apart too: the second opinion takes no proof on trust
        super().__init__(robot, world, body_pairs(robot, world, drop_apart=False))
        gm = robot.collision_model
        self._gm = gm
        self._gd = pin.GeometryData(gm)
        self._model = robot.model
        self._data = robot.model.createData()
        self._q_pin = robot.space.q_pin
        self._robot_objects = [
            fcl.CollisionObject(fcl_geometry(g.geometry, f"link geometry '{g.name}'"))
            for g in gm.geometryObjects
        ]
        self._obstacle_objects = [
            fcl.CollisionObject(fcl_obstacle(o), _tf(o.pose)) for o in world.obstacles
        ]
        self._pair_objects = [
            (
                self._robot_objects[p.a],
                self._obstacle_objects[p.b] if p.b_is_obstacle else self._robot_objects[p.b],
            )
            for p in self.pairs
        ]
        self._request = fcl.CollisionRequest()
        # a pair closer than its padding (`CollisionChecker.padding`) collides. A distance
        # query is slow, so it runs only where the geometries' boxes, grown by their
        # padding, touch (a padded mesh lies inside its grown box)
        m = robot.geometry_margins
        self._boxes = {
            i: _grown_box(g.geometry, float(m[i]))
            for i, g in enumerate(gm.geometryObjects)
            if m[i] > 0
        }
        self._box_pairs = [
            (
                self._boxes[p.a][0] if p.a in self._boxes else o1,
                o2 if p.b_is_obstacle or p.b not in self._boxes else self._boxes[p.b][0],
            )
            for p, (o1, o2) in zip(self.pairs, self._pair_objects, strict=True)
        ]

    def _place(self, q: np.ndarray) -> None:
        pin.forwardKinematics(self._model, self._data, self._q_pin(q))
        pin.updateGeometryPlacements(self._model, self._data, self._gm, self._gd)
        for obj, M in zip(self._robot_objects, self._gd.oMg, strict=True):
            obj.setTransform(fcl.Transform(M.rotation, M.translation))
        for i, (box, centre) in self._boxes.items():
            M = self._gd.oMg[i]
            box.setTransform(fcl.Transform(M.rotation, M.rotation @ centre + M.translation))

    def _collide(self, k: int) -> bool:
        """True if pair k collides (closer than its padding, where it has some)."""
        o1, o2 = self._pair_objects[k]
        if fcl.collide(o1, o2, self._request, fcl.CollisionResult()):
            return True
        pad = self.padding[k]
        if not pad > 0:
            return False
        b1, b2 = self._box_pairs[k]
        if not fcl.collide(b1, b2, self._request, fcl.CollisionResult()):
            return False
        return fcl.distance(o1, o2, fcl.DistanceRequest(), fcl.DistanceResult()) < pad

    def is_valid(self, q: np.ndarray) -> bool:
        """True if `q` is collision-free."""
        self.checks += 1
        self._place(q)
        return not any(self._collide(k) for k in range(len(self.pairs)))

    def colliding_pairs(self, q: np.ndarray) -> list[tuple[str, str]]:
        """Names of every colliding pair at `q`."""
        self._place(q)
        return [p.names for k, p in enumerate(self.pairs) if self._collide(k)]
