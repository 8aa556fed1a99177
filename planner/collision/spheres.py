"""Bounding spheres of collision geometry: outer spheres that contain it, inner ones inside it.

The sphere level of the collision hierarchy (`planner.collision.hierarchy`) decides most
states without touching the meshes, and it may only do so when it is provably right:

- **outer spheres contain every triangle**, not only every vertex. A sphere is convex,
  so it contains a triangle when it contains the triangle's three vertices; every
  triangle (after splitting long ones) is assigned to one sphere holding all three of its
  vertices. A state free under the outer spheres is free on the meshes.
- **inner spheres lie inside a closed (watertight) mesh**: a sphere at depth d inside
  it with radius below d. If an inner sphere overlaps a solid obstacle that the link
  cannot contain, the link's surface crosses the obstacle: the state collides.

How tight the outer cover is, is a matter of speed only. Each outer sphere is centred
at an interior point of depth d (distance to the surface) with radius r <= d + eps, so
no point of it lies more than eps outside the geometry (the segment from the centre to
any point of the sphere leaves the volume after at least d). The cover is a greedy set
cover of the (split) triangles by such spheres, candidates on a grid inside the volume
and at the triangles themselves; `eps` grows until at most `max_spheres` suffice.
Non-watertight meshes are covered the same way with depths measured in their convex
hull (which contains them), and get no inner spheres.

Primitives (spheres, capsules, cylinders, boxes) get analytic or triangulated covers.
Covers are cached on disk keyed by the geometry's content (`PLANNER_CACHE`, default
`~/.cache/planner`), so a robot's spheres are computed once.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass

import coal
import numpy as np

ALGORITHM = "spheres-v1"  # part of the cache key: change it when the algorithm changes


@dataclass(frozen=True)
class SphereSettings:
    """Knobs of the cover (lengths [m])."""

    protrusion: float = 0.01  # eps: no outer sphere reaches farther outside the geometry
    max_spheres: int = 48  # outer spheres per geometry; eps grows until they suffice
    max_inner: int = 8  # inner spheres per geometry
    min_inner_radius: float = 0.01  # inner spheres smaller than this decide little
    max_candidates: int = 6000  # interior grid points tried as centres


@dataclass(frozen=True)
class SphereSet:
    """Spheres of one geometry, in the geometry's own frame."""

    outer_centres: np.ndarray  # (n, 3)
    outer_radii: np.ndarray  # (n,)
    inner_centres: np.ndarray  # (m, 3)
    inner_radii: np.ndarray  # (m,)
    protrusion: float  # [m] bound on how far the outer cover reaches outside

    @property
    def bound(self) -> tuple[np.ndarray, float]:
        """(centre (3,), radius): one sphere that contains every outer sphere."""
        c = 0.5 * (self.outer_centres.min(axis=0) + self.outer_centres.max(axis=0))
        r = float(np.max(np.linalg.norm(self.outer_centres - c, axis=1) + self.outer_radii))
        return c, r

    def transformed(self, T: np.ndarray) -> SphereSet:
        """The same spheres with centres mapped by the rigid transform T (4, 4)."""
        R, t = T[:3, :3], T[:3, 3]
        return SphereSet(
            self.outer_centres @ R.T + t,
            self.outer_radii,
            self.inner_centres @ R.T + t if len(self.inner_centres) else self.inner_centres,
            self.inner_radii,
            self.protrusion,
        )


def mesh_triangles(geom: coal.BVHModelBase) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and triangle indices (T, 3) of a coal mesh."""
    V = np.asarray(geom.vertices(), dtype=float)
    F = np.array([[geom.tri_indices(i)[k] for k in range(3)] for i in range(geom.num_tris)])
    return V, F.reshape(-1, 3).astype(np.int64)


# -- the cache -------------------------------------------------------------------------------


def cache_dir() -> str:
    """Where covers are cached: `$PLANNER_CACHE/spheres`, default `~/.cache/planner/spheres`."""
    base = os.environ.get("PLANNER_CACHE") or os.path.join(
        os.path.expanduser("~"), ".cache", "planner"
    )
    return os.path.join(base, "spheres")


def geometry_key(geom: coal.CollisionGeometry, settings: SphereSettings) -> str:
    """A content hash of a geometry and the cover settings."""
    h = hashlib.sha256()
    h.update(f"{ALGORITHM}|{type(geom).__name__}|{settings}".encode())
    if isinstance(geom, coal.BVHModelBase):
        V, F = mesh_triangles(geom)
        h.update(np.ascontiguousarray(V).tobytes())
        h.update(np.ascontiguousarray(F).tobytes())
    elif isinstance(geom, coal.ConvexBase):
        h.update(np.ascontiguousarray(np.asarray(geom.points(), dtype=float)).tobytes())
    else:
        for attr in ("radius", "halfLength", "halfSide"):
            if hasattr(geom, attr):
                h.update(np.atleast_1d(np.asarray(getattr(geom, attr), dtype=float)).tobytes())
    return h.hexdigest()[:32]


def cached_spheres(
    geom: coal.CollisionGeometry, settings: SphereSettings | None = None
) -> SphereSet:
    """`spheres_of_geometry`, read from or written to the on-disk cache."""
    settings = settings or SphereSettings()
    path = os.path.join(cache_dir(), geometry_key(geom, settings) + ".npz")
    if os.path.isfile(path):
        try:
            with np.load(path) as z:
                return SphereSet(
                    z["outer_centres"],
                    z["outer_radii"],
                    z["inner_centres"],
                    z["inner_radii"],
                    float(z["protrusion"]),
                )
        except (OSError, KeyError, ValueError):
            pass  # a broken cache file is recomputed
    from planner.collision.sphere_cover import spheres_of_geometry  # a cache miss: compute

    s = spheres_of_geometry(geom, settings)
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        tmp = f"{path}.{os.getpid()}.tmp.npz"
        np.savez(
            tmp,
            outer_centres=s.outer_centres,
            outer_radii=s.outer_radii,
            inner_centres=s.inner_centres,
            inner_radii=s.inner_radii,
            protrusion=s.protrusion,
        )
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only home: the cover is recomputed next time
    return s


__all__ = [
    "mesh_triangles",
    "SphereSet",
    "SphereSettings",
    "cache_dir",
    "cached_spheres",
    "geometry_key",
]
