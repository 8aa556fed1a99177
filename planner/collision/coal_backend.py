"""Collision checking with coal (FCL's maintained successor) through Pinocchio's broad phase.

The default backend: one call into C++ per configuration (FK, geometry placements,
broad phase, narrow phase), about 15 us for the Panda among ten boxes.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from planner.collision.base import CollisionChecker
from planner.errors import InvalidValue, MeshNotFound
from planner.world.geometry import Box, Cylinder, Mesh, Obstacle, Shape, Sphere, World
from planner.model.robot import Robot


@dataclass(frozen=True)
class Proximity:
    """Closest points between two bodies: distance [m] (< 0 when penetrating), witness points."""

    names: tuple[str, str]
    distance: float
    point_a: np.ndarray  # (3,) on the robot body, world frame
    point_b: np.ndarray  # (3,) on the other body, world frame
    geometry_a: int  # robot collision geometry index of body a


def coal_shape(shape: Shape, owner: str) -> coal.CollisionGeometry:
    """A coal geometry for an obstacle shape."""
    if isinstance(shape, Box):
        return coal.Box(*[float(s) for s in shape.size])
    if isinstance(shape, Sphere):
        return coal.Sphere(float(shape.radius))
    if isinstance(shape, Cylinder):
        return coal.Cylinder(float(shape.radius), float(shape.length))
    if isinstance(shape, Mesh):
        import os

        if not os.path.isfile(shape.path):
            raise MeshNotFound(shape.path, owner)
        loader = coal.MeshLoader()
        try:
            return loader.load(shape.path, np.asarray(shape.scale, dtype=float))
        except Exception as e:  # assimp errors arrive as RuntimeError or ValueError
            raise InvalidValue(owner, f"cannot read mesh '{shape.path}' ({e})") from None
    raise InvalidValue(owner, f"unknown shape {shape!r}")


class CoalChecker(CollisionChecker):
    """coal broad-phase collision checking (the default backend).

    `convex_hulls=True` replaces each link mesh by its convex hull: a superset of the
    mesh, so a configuration it calls free is free for the mesh too.
    """

    backend = "coal"

    def __init__(self, robot: Robot, world: World, *, convex_hulls: bool = False):
        super().__init__(robot, world)
        self.convex_hulls = convex_hulls
        gm = self._geometry_model(convex_hulls)
        self.geometry_model = gm
        self._n_robot = robot.collision_model.ngeoms
        self.geometry_data = pin.GeometryData(gm)
        self._model = robot.model
        self._data = robot.model.createData()
        # The dynamic AABB tree: its array variant and SaP miss collisions here (measured:
        # 80 % and 99.97 % agreement with the all-pairs check on 3000 random Panda states).
        self._manager = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(
            self._model, gm, self.geometry_data
        )
        self._q_pin = robot.q_pin
        self._pair_names = [p.names for p in self.pairs]
        # Convex hulls contain their meshes: a state free for the hulls is free for the
        # meshes, and hull queries are cheaper (GJK instead of BVH traversal). So a plain
        # check asks the hulls first and the meshes only when the hulls touch, and margin
        # queries (clearance certificates) run on the hulls alone.
        self._hull_model = gm if convex_hulls else self._geometry_model(True)
        self._hull_data = pin.GeometryData(self._hull_model)
        self._hull_manager = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(
            self._model, self._hull_model, self._hull_data
        )
        self._margin_data = pin.GeometryData(self._hull_model)
        self._margin_manager = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(
            self._model, self._hull_model, self._margin_data
        )
        # the same on the exact geometry, for where a hull is too coarse (a hand's hull
        # spans the gap between its fingers, where grasped objects sit)
        self._exact_margin_data = pin.GeometryData(gm)
        self._exact_margin_manager = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(
            self._model, gm, self._exact_margin_data
        )
        ng = gm.ngeoms
        ia = np.array([p.a for p in self.pairs], dtype=np.int64)
        ib = np.array([p.b + self._n_robot if p.b_is_obstacle else p.b for p in self.pairs])
        self._margin_flat = ia * ng + ib  # upper triangle: ia < ib for every pair
        self._margins = np.zeros((ng, ng))

    def _geometry_model(self, convex_hulls: bool) -> pin.GeometryModel:
        """Robot geometries (deep copies, or their hulls), obstacles, and the checked pairs."""
        gm = pin.GeometryModel()
        hulls = [h.clone() for h in self.robot.collision_hulls] if convex_hulls else None
        for i, g in enumerate(self.robot.collision_model.geometryObjects):
            g = g.copy()
            # own a deep copy: the broad phase caches bounding volumes of its geometries,
            # and a change to a geometry shared with another model would silently break it
            g.geometry = hulls[i] if hulls is not None else g.geometry.clone()
            gm.addGeometryObject(g)
        n_robot = gm.ngeoms
        for o in self.world.obstacles:
            gm.addGeometryObject(_obstacle_object(o))
        for p in self.pairs:
            gm.addCollisionPair(pin.CollisionPair(p.a, p.b + n_robot if p.b_is_obstacle else p.b))
        return gm

    def is_valid(self, q: np.ndarray) -> bool:
        """True if `q` is collision-free (hulls first, the exact geometry where they touch)."""
        self.checks += 1
        qp = self._q_pin(q)
        model, data = self._model, self._data
        if not pin.computeCollisions(model, data, self._hull_manager, qp, True):
            return True
        if self.convex_hulls:
            return False
        return not pin.computeCollisions(model, data, self._manager, qp, True)

    def is_valid_with_margins(
        self, q: np.ndarray, margins: np.ndarray, *, exact: bool = False
    ) -> bool:
        """True if every pair k is at least `margins[k]` [m] apart at `q` (one broad-phase query).

        With margins this is a clearance certificate: the distance of pair k exceeds
        `margins[k]` wherever the answer is True. The query runs on the convex hulls
        (cheap, conservative), or on the exact geometry with `exact=True`.
        """
        self.checks += 1
        self._margins.flat[self._margin_flat] = margins
        if exact:
            data, model = self._exact_margin_data, self.geometry_model
            manager = self._exact_margin_manager
        else:
            data, model, manager = self._margin_data, self._hull_model, self._margin_manager
        data.setSecurityMargins(model, self._margins, True, False)
        return not pin.computeCollisions(self._model, self._data, manager, self._q_pin(q), True)

    def colliding_pairs(self, q: np.ndarray) -> list[tuple[str, str]]:
        """Names of every colliding pair at `q`."""
        pin.computeCollisions(
            self._model, self._data, self.geometry_model, self.geometry_data, self._q_pin(q), False
        )
        return [
            self._pair_names[k]
            for k, r in enumerate(self.geometry_data.collisionResults)
            if r.isCollision()
        ]

    def proximities(self, q: np.ndarray, *, obstacles_only: bool = False) -> list[Proximity]:
        """Closest points of every checked pair at `q` (distance < 0 when penetrating)."""
        pin.computeDistances(
            self._model, self._data, self.geometry_model, self.geometry_data, self._q_pin(q)
        )
        out = []
        for k, r in enumerate(self.geometry_data.distanceResults):
            p = self.pairs[k]
            if obstacles_only and not p.b_is_obstacle:
                continue
            out.append(
                Proximity(
                    p.names,
                    float(r.min_distance),
                    np.array(r.getNearestPoint1()),
                    np.array(r.getNearestPoint2()),
                    p.a,
                )
            )
        return out

    def clearance(self, q: np.ndarray) -> float:
        """The smallest distance [m] over all checked pairs at `q` (< 0 when in collision)."""
        pin.computeDistances(
            self._model, self._data, self.geometry_model, self.geometry_data, self._q_pin(q)
        )
        return float(
            min((r.min_distance for r in self.geometry_data.distanceResults), default=np.inf)
        )


def _obstacle_object(o: Obstacle) -> pin.GeometryObject:
    T = o.pose
    placement = pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())
    geom = coal_shape(o.shape, f"obstacle '{o.name}'")
    return pin.GeometryObject(o.name, 0, 0, placement, geom)
