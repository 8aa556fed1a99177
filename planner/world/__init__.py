"""The world: obstacle shapes and poses, allowed contacts; no collision backend here."""

from planner.world.shapes import SHAPE_TYPES, Box, Cylinder, Mesh, Shape, ShapeTable, Sphere
from planner.world.world import Obstacle, World, min_feature_size

__all__ = [
    "SHAPE_TYPES",
    "Box",
    "Cylinder",
    "Mesh",
    "Obstacle",
    "Shape",
    "ShapeTable",
    "Sphere",
    "World",
    "min_feature_size",
]
