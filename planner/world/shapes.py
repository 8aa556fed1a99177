"""Obstacle shapes, independent of any collision backend, and the one table that dispatches on them.

Every consumer that turns a shape into something (a coal geometry, a viewer mesh, a feature
size, bounding corners) does it through a `ShapeTable`: one function per shape type, checked
to be complete when the table is made, so a new shape type cannot be forgotten silently.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

import numpy as np

from planner.errors import InvalidValue

T = TypeVar("T")


@dataclass(frozen=True)
class Box:
    """A box centred on its frame; `size` holds the full side lengths x, y, z [m]."""

    size: tuple[float, float, float]


@dataclass(frozen=True)
class Sphere:
    """A sphere centred on its frame."""

    radius: float  # [m]


@dataclass(frozen=True)
class Cylinder:
    """A cylinder centred on its frame, axis along z."""

    radius: float  # [m]
    length: float  # [m], full height


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh from a file (anything assimp reads: STL, OBJ, DAE, ...)."""

    path: str
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)


Shape = Box | Sphere | Cylinder | Mesh
SHAPE_TYPES: tuple[type, ...] = (Box, Sphere, Cylinder, Mesh)


class ShapeTable(Generic[T]):
    """One function per shape type: `table(shape, owner)` calls the one for `type(shape)`.

    The table must cover every type of `SHAPE_TYPES`; `owner` names the obstacle in the
    error raised for an object that is not a shape.
    """

    def __init__(self, what: str, entries: Mapping[type, Callable[[Any], T]]):
        missing = [t.__name__ for t in SHAPE_TYPES if t not in entries]
        if missing:
            raise TypeError(f"shape table '{what}' lacks {', '.join(missing)}")
        self.what = what
        self._entries = dict(entries)

    def __call__(self, shape: Shape, owner: str = "shape") -> T:
        """The entry for `type(shape)` applied to it; `owner` names the shape in errors."""
        fn = self._entries.get(type(shape))
        if fn is None:
            raise InvalidValue(owner, f"unknown shape {shape!r}")
        return fn(shape)

    def __repr__(self) -> str:
        return f"ShapeTable({self.what!r})"


shape_dimensions: ShapeTable[tuple[float, ...]] = ShapeTable(
    "dimensions",
    {
        Box: lambda s: tuple(s.size),
        Sphere: lambda s: (s.radius,),
        Cylinder: lambda s: (s.radius, s.length),
        Mesh: lambda s: tuple(s.scale),
    },
)

# The thinnest dimension [m]: what a link could slip through between two checked states.
# A mesh counts as 1 cm (its thinnest wall is not known without reading it).
feature_size: ShapeTable[float] = ShapeTable(
    "feature size",
    {
        Box: lambda s: float(min(s.size)),
        Sphere: lambda s: 2.0 * float(s.radius),
        Cylinder: lambda s: float(min(2.0 * s.radius, s.length)),
        Mesh: lambda s: 0.01,
    },
)


def check_shape(shape: Shape, owner: str) -> None:
    """Raise unless `shape` is a shape with positive, finite dimensions."""
    dims = shape_dimensions(shape, owner)
    if isinstance(shape, Box) and len(dims) != 3:
        raise InvalidValue(owner, f"box size needs 3 values, got {len(dims)}")
    if not all(np.isfinite(d) and d > 0 for d in dims):
        raise InvalidValue(owner, f"dimensions must be positive, got {dims}")


__all__ = [
    "SHAPE_TYPES",
    "Box",
    "Cylinder",
    "Mesh",
    "Shape",
    "ShapeTable",
    "Sphere",
    "check_shape",
    "feature_size",
    "shape_dimensions",
]
