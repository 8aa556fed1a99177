"""Point clouds as obstacles: voxelised into an `Octree`, and sampled from shapes' surfaces.

A cloud becomes occupied voxels on octomap's grid (`planner.world.octomap`): every voxel
that holds a point is occupied, whole. Sampling shape surfaces gives the clouds the tests
and benchmarks use in place of primitives, as a camera would see them: the voxels do not
contain the shapes (at 1 cm samples and voxels, a few per cent of a surface lies outside
every voxel, by up to about 5 mm), so a path clear of the cloud is clear of what was
sensed, not of the shapes themselves.
"""

from __future__ import annotations

import math

import numpy as np

from planner.errors import InvalidValue
from planner.world.octomap import voxel_centres
from planner.world.shapes import Box, Cylinder, Mesh, Octree, ShapeTable, Sphere
from planner.world.world import Obstacle


def octree_from_points(points: np.ndarray, resolution: float, source: str = "") -> Octree:
    """The voxels of side `resolution` [m] that hold `points` (N, 3) [m]."""
    if not (np.isfinite(resolution) and resolution > 0):
        raise InvalidValue(
            f"point cloud {source}".strip(), f"resolution must be > 0, got {resolution!r}"
        )
    return Octree(voxel_centres(points, resolution), resolution, source)


def _grid(lo: float, hi: float, spacing: float) -> np.ndarray:
    """Values from lo to hi (both included), at most `spacing` apart."""
    return np.linspace(lo, hi, max(2, int(math.ceil((hi - lo) / spacing)) + 1))


def _box(s: Box, spacing: float) -> np.ndarray:
    half = 0.5 * np.asarray(s.size, dtype=float)
    faces = []
    for axis in range(3):
        u, v = [a for a in range(3) if a != axis]
        U, V = np.meshgrid(_grid(-half[u], half[u], spacing), _grid(-half[v], half[v], spacing))
        for sign in (-1.0, 1.0):
            p = np.zeros((U.size, 3))
            p[:, u], p[:, v], p[:, axis] = U.ravel(), V.ravel(), sign * half[axis]
            faces.append(p)
    return np.vstack(faces)


def _ring(radius: float, z: float, spacing: float) -> np.ndarray:
    n = max(1, int(math.ceil(2 * math.pi * radius / spacing)))
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    return np.column_stack([radius * np.cos(a), radius * np.sin(a), np.full(n, z)])


def _cylinder(s: Cylinder, spacing: float) -> np.ndarray:
    h = 0.5 * s.length
    side = [_ring(s.radius, z, spacing) for z in _grid(-h, h, spacing)]
    caps = [_ring(r, z, spacing) for r in _grid(0.0, s.radius, spacing) for z in (-h, h)]
    return np.vstack(side + caps)


def _sphere(s: Sphere, spacing: float) -> np.ndarray:
    """A Fibonacci lattice: about one point per spacing**2 of surface, evenly spread."""
    n = max(4, int(math.ceil(2.0 * 4 * math.pi * s.radius**2 / spacing**2)))
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    r = np.sqrt(1.0 - z * z)
    phi = math.pi * (1.0 + math.sqrt(5.0)) * k
    return s.radius * np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def _mesh(s: Mesh, spacing: float) -> np.ndarray:
    raise InvalidValue(f"mesh '{s.path}'", "sampling a mesh file's surface is not supported")


# Shape -> points (N, 3) on its surface in its own frame, at most `spacing` apart.
_SURFACE: ShapeTable = ShapeTable(
    "surface samples",
    {
        Box: lambda s: lambda spacing: _box(s, spacing),
        Sphere: lambda s: lambda spacing: _sphere(s, spacing),
        Cylinder: lambda s: lambda spacing: _cylinder(s, spacing),
        Mesh: lambda s: lambda spacing: _mesh(s, spacing),
        Octree: lambda s: lambda spacing: np.array(s.centres),
    },
)


def surface_points(obstacle: Obstacle, spacing: float) -> np.ndarray:
    """Points (N, 3) [m] on the obstacle's surface, in the world, at most `spacing` apart.

    An octree gives its voxel centres; a mesh file is not supported.
    """
    if not spacing > 0:
        raise InvalidValue("surface spacing", f"must be > 0, got {spacing!r}")
    local = _SURFACE(obstacle.shape, f"obstacle '{obstacle.name}'")(float(spacing))
    return local @ obstacle.pose[:3, :3].T + obstacle.pose[:3, 3]


__all__ = ["octree_from_points", "surface_points"]
