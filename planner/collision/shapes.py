"""Obstacle shapes as coal geometries: the one place a world shape becomes collision geometry.

The python-fcl backend translates these coal geometries (`fcl_backend.fcl_geometry`), so
both backends check exactly the same shapes, meshes included.
"""

from __future__ import annotations

import os

import coal
import numpy as np
import pinocchio as pin

from planner.errors import InvalidValue, MeshNotFound
from planner.model.spatial import se3
from planner.world.shapes import Box, Cylinder, Mesh, Octree, Shape, ShapeTable, Sphere
from planner.world.world import Obstacle


def bvh_mesh(vertices: np.ndarray, triangles: np.ndarray, kind: type = coal.BVHModelOBBRSS):
    """A coal BVH mesh (of class `kind`) from vertices (V, 3) and triangle indices (T, 3)."""
    bvh = kind()
    bvh.beginModel(len(triangles), len(vertices))
    bvh.addVertices(np.asarray(vertices, dtype=float))
    bvh.addTriangles(np.asarray(triangles, dtype=np.int64))
    bvh.endModel()
    return bvh


def local_box(geometry: coal.CollisionGeometry) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) (3,) of the geometry's box in its own frame.

    Computed on a clone: a broad phase caches the bounding volumes of its geometries, and
    recomputing them on shared geometry silently breaks it.
    """
    geo = geometry.clone()
    geo.computeLocalAABB()
    return np.asarray(geo.aabb_local.min_), np.asarray(geo.aabb_local.max_)


def _mesh(shape: Mesh, owner: str) -> coal.CollisionGeometry:
    if shape.vertices is not None and shape.triangles is not None:  # inline
        return bvh_mesh(shape.vertices * np.asarray(shape.scale, dtype=float), shape.triangles)
    if not os.path.isfile(shape.path):
        raise MeshNotFound(shape.path, owner)
    try:
        return coal.MeshLoader().load(shape.path, np.asarray(shape.scale, dtype=float))
    except Exception as e:  # assimp errors arrive as RuntimeError or ValueError
        raise InvalidValue(owner, f"cannot read mesh '{shape.path}' ({e})") from None


_COAL: ShapeTable[coal.CollisionGeometry] = ShapeTable(
    "coal",
    {
        Box: lambda s: coal.Box(*[float(v) for v in s.size]),
        Sphere: lambda s: coal.Sphere(float(s.radius)),
        Cylinder: lambda s: coal.Cylinder(float(s.radius), float(s.length)),
        Mesh: lambda s: s,  # read in `coal_shape`, which knows the owner for the error
        # the voxel centres sit mid-voxel on octomap's grid: each lands in its own voxel
        Octree: lambda s: coal.makeOctree(np.asarray(s.centres, dtype=float), s.resolution),
    },
)


def coal_shape(shape: Shape, owner: str) -> coal.CollisionGeometry:
    """A coal geometry for an obstacle shape; `owner` names the obstacle in errors."""
    geom = _COAL(shape, owner)
    return _mesh(geom, owner) if isinstance(geom, Mesh) else geom


def obstacle_object(o: Obstacle) -> pin.GeometryObject:
    """An obstacle as a Pinocchio geometry object fixed to the world (joint 0, frame 0)."""
    return pin.GeometryObject(
        o.name, 0, 0, se3(o.pose), coal_shape(o.shape, f"obstacle '{o.name}'")
    )


def geometry_model(robot, world, pairs, *, convex_hulls: bool) -> pin.GeometryModel:
    """Robot geometries (deep copies, or their convex hulls), then obstacles, with `pairs`.

    Robot geometry i keeps index i; obstacle k gets index `ngeoms + k`. Every model owns
    deep copies: a broad phase caches the bounding volumes of its geometries, and a change
    to a geometry shared with another model would silently break it.
    """
    gm = pin.GeometryModel()
    hulls = [h.clone() for h in robot.collision_hulls] if convex_hulls else None
    for i, g in enumerate(robot.collision_model.geometryObjects):
        g = g.copy()
        g.geometry = hulls[i] if hulls is not None else g.geometry.clone()
        gm.addGeometryObject(g)
    n_robot = gm.ngeoms
    for o in world.obstacles:
        gm.addGeometryObject(obstacle_object(o))
    for p in pairs:
        gm.addCollisionPair(pin.CollisionPair(p.a, p.b + n_robot if p.b_is_obstacle else p.b))
    return gm


__all__ = ["bvh_mesh", "coal_shape", "local_box", "geometry_model", "obstacle_object"]
