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
cover of the (split) triangles, grouped into small patches, by such spheres, candidates
on a grid inside the volume and at the patches themselves; `eps` grows until at most
`max_spheres` suffice. It is numpy and scipy only (no compiled code to build first),
and its memory is bounded by chunks: seconds and a few hundred MB for a new robot.
Non-watertight meshes are covered the same way with depths measured in their convex
hull (which contains them), and get no inner spheres.

Primitives (spheres, capsules, cylinders, boxes) get analytic or triangulated covers.
Covers are cached on disk keyed by the geometry's content (`PLANNER_CACHE`, default
`~/.cache/planner`), so a robot's spheres are computed once.
"""

from __future__ import annotations

import hashlib
import os
import sys
import time
from collections.abc import Sequence

import coal
import numpy as np

from planner.collision.sphere_set import SphereSet, SphereSettings, mesh_triangles

ALGORITHM = "spheres-v5"  # part of the cache key: change it when the algorithm changes
# Shipped covers made by an earlier algorithm, still read: every cover is conservative
# (each radius measured on every vertex it covers), and these are the tighter ones for the
# shipped robots (Panda: 175 spheres against 237 at the same mean protrusion).
SHIPPED_ALGORITHMS = (ALGORITHM, "spheres-v4")


def cache_dir() -> str:
    """Where covers are cached: `$PLANNER_CACHE/spheres`, default `~/.cache/planner/spheres`."""
    base = os.environ.get("PLANNER_CACHE") or os.path.join(
        os.path.expanduser("~"), ".cache", "planner"
    )
    return os.path.join(base, "spheres")


def geometry_key(
    geom: coal.CollisionGeometry, settings: SphereSettings, algorithm: str = ALGORITHM
) -> str:
    """A content hash of a geometry, the cover settings and the algorithm."""
    h = hashlib.sha256()
    h.update(f"{algorithm}|{type(geom).__name__}|{settings}".encode())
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


BUNDLED = os.path.join(
    os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data", "spheres"
)


def _read(path: str) -> SphereSet | None:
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
        return None  # absent or broken: recomputed


def write_spheres(s: SphereSet, path: str) -> None:
    """Write a cover as `.npz` (atomically: a reader never sees half a file)."""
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


def _stored(geom: coal.CollisionGeometry, settings: SphereSettings) -> SphereSet | None:
    """The shipped or cached cover of `geom`, None if there is none."""
    for algorithm in SHIPPED_ALGORITHMS:
        found = _read(os.path.join(BUNDLED, geometry_key(geom, settings, algorithm) + ".npz"))
        if found is not None:
            return found
    return _read(os.path.join(cache_dir(), geometry_key(geom, settings) + ".npz"))


def cached_spheres(
    geom: coal.CollisionGeometry, settings: SphereSettings | None = None
) -> SphereSet:
    """`spheres_of_geometry`: shipped, cached, or computed (and then cached).

    First the covers shipped with the package (example-robot-data's robots, made by
    `scripts/build_sphere_cache.py`), then the on-disk cache, else computed and written
    to the cache.
    """
    settings = settings or SphereSettings()
    found = _stored(geom, settings)
    if found is not None:
        return found
    name = geometry_key(geom, settings) + ".npz"
    from planner.collision.sphere_cover import spheres_of_geometry  # a cache miss: compute

    s = spheres_of_geometry(geom, settings)
    try:
        write_spheres(s, os.path.join(cache_dir(), name))
    except OSError:
        pass  # a read-only home: the cover is recomputed next time
    return s


def robot_spheres(
    geometries: Sequence[tuple[str, coal.CollisionGeometry]],
    settings: SphereSettings | None = None,
    *,
    robot: str = "robot",
) -> list[SphereSet]:
    """`cached_spheres` of each (name, geometry) of a robot, with progress on stderr.

    A robot seen for the first time has its covers computed (seconds per link): one line
    per computed cover says which, so a first run does not look hung.
    """
    settings = settings or SphereSettings()
    out = [_stored(g, settings) for _, g in geometries]
    missing = [i for i, s in enumerate(out) if s is None]
    t0 = time.perf_counter()
    for k, i in enumerate(missing):
        name, geom = geometries[i]
        print(
            f"planner: building sphere covers for {robot}: "
            f"link {k + 1}/{len(missing)} ({name}) ...",
            file=sys.stderr,
            flush=True,
        )
        out[i] = cached_spheres(geom, settings)
    if missing:
        print(
            f"planner: built sphere covers for {robot} in {time.perf_counter() - t0:.1f} s"
            f" (cached in {cache_dir()})",
            file=sys.stderr,
            flush=True,
        )
    return out  # type: ignore[return-value]


__all__ = [
    "BUNDLED",
    "robot_spheres",
    "write_spheres",
    "mesh_triangles",
    "SphereSet",
    "SphereSettings",
    "cache_dir",
    "cached_spheres",
    "geometry_key",
]
