"""The world: obstacle shapes and poses, allowed contacts, attached bodies, padding; no backend."""

from planner.world.attached import AttachedBody, CollisionPadding
from planner.world.pointcloud import octree_from_points, surface_points
from planner.world.shapes import (
    SHAPE_TYPES,
    Box,
    Cylinder,
    Mesh,
    Octree,
    Shape,
    ShapeTable,
    Sphere,
)
from planner.world.world import Obstacle, World, min_feature_size

__all__ = [
    "SHAPE_TYPES",
    "AttachedBody",
    "Box",
    "CollisionPadding",
    "Cylinder",
    "Mesh",
    "Obstacle",
    "Octree",
    "Shape",
    "ShapeTable",
    "Sphere",
    "World",
    "min_feature_size",
    "octree_from_points",
    "surface_points",
]
