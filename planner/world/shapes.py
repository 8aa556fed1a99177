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


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh from a file (anything assimp reads: STL, OBJ, DAE, ...), or given inline.

    An inline mesh (a `shape_msgs/Mesh`) carries `vertices` (V, 3) [m] and `triangles`
    (T, 3) vertex indices; its `path` is then only a label for messages.
    """

    path: str
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    vertices: np.ndarray | None = None
    triangles: np.ndarray | None = None

    def __post_init__(self):
        if (self.vertices is None) != (self.triangles is None):
            raise InvalidValue(f"mesh '{self.path}'", "needs both vertices and triangles")
        if self.vertices is None:
            return
        v = np.array(self.vertices, dtype=float)
        t = np.array(self.triangles, dtype=np.int64)
        where = f"mesh '{self.path}'"
        if v.ndim != 2 or v.shape[1] != 3 or not len(v) or not np.all(np.isfinite(v)):
            raise InvalidValue(where, f"vertices must be finite (V, 3), got shape {v.shape}")
        if t.ndim != 2 or t.shape[1] != 3 or not len(t):
            raise InvalidValue(where, f"triangles must be (T, 3) vertex indices, got {t.shape}")
        if t.min() < 0 or t.max() >= len(v):
            raise InvalidValue(where, f"a triangle's vertex index is outside [0, {len(v) - 1}]")
        v.flags.writeable = t.flags.writeable = False
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "triangles", t)

    @property
    def inline(self) -> bool:
        """True if the triangles are given here rather than read from `path`."""
        return self.vertices is not None


@dataclass(frozen=True, eq=False)
class Octree:
    """Occupied voxels (from a point cloud or an octomap): cubes of side `resolution`.

    `centres` (N, 3) [m] are the voxel centres in the obstacle's frame, on the grid
    (k + 1/2) * resolution (octomap's grid), each voxel once. The voxels, not the points
    they came from, are the obstacle: a path clear of it clears every occupied voxel.
    """

    centres: np.ndarray
    resolution: float  # [m] voxel side
    source: str = ""  # what it was read from, for messages

    def __post_init__(self):
        c = np.array(self.centres, dtype=float)
        if c.ndim != 2 or c.shape[1] != 3:
            raise InvalidValue("octree", f"voxel centres must be (N, 3), got {c.shape}")
        if not np.all(np.isfinite(c)):
            raise InvalidValue("octree", "voxel centres must be finite")
        c.flags.writeable = False
        object.__setattr__(self, "centres", c)
        object.__setattr__(self, "resolution", float(self.resolution))

    @property
    def lower(self) -> np.ndarray:
        """(3,) [m] lowest corner of the occupied voxels, in the obstacle's frame."""
        return self.centres.min(axis=0) - 0.5 * self.resolution

    @property
    def upper(self) -> np.ndarray:
        """(3,) [m] highest corner of the occupied voxels, in the obstacle's frame."""
        return self.centres.max(axis=0) + 0.5 * self.resolution

    def __repr__(self) -> str:
        return f"Octree({len(self.centres)} voxels of {self.resolution:g} m)"


Shape = Box | Sphere | Cylinder | Mesh | Octree
SHAPE_TYPES: tuple[type, ...] = (Box, Sphere, Cylinder, Mesh, Octree)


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
        Octree: lambda s: (s.resolution,),
    },
)

# The thinnest dimension [m]: what a link could slip through between two checked states.
# A mesh counts as 1 cm (its thinnest wall is not known without reading it); an octree as
# one voxel.
feature_size: ShapeTable[float] = ShapeTable(
    "feature size",
    {
        Box: lambda s: float(min(s.size)),
        Sphere: lambda s: 2.0 * float(s.radius),
        Cylinder: lambda s: float(min(2.0 * s.radius, s.length)),
        Mesh: lambda s: 0.01,
        Octree: lambda s: s.resolution,
    },
)


def check_shape(shape: Shape, owner: str) -> None:
    """Raise unless `shape` is a shape with positive, finite dimensions."""
    dims = shape_dimensions(shape, owner)
    if isinstance(shape, Box) and len(dims) != 3:
        raise InvalidValue(owner, f"box size needs 3 values, got {len(dims)}")
    if not all(np.isfinite(d) and d > 0 for d in dims):
        raise InvalidValue(owner, f"dimensions must be positive, got {dims}")
    if isinstance(shape, Octree) and len(shape.centres) == 0:
        raise InvalidValue(owner, "the octree has no occupied voxel")


__all__ = [
    "SHAPE_TYPES",
    "Box",
    "Cylinder",
    "Mesh",
    "Octree",
    "Shape",
    "ShapeTable",
    "Sphere",
    "check_shape",
    "feature_size",
    "shape_dimensions",
]
