"""A geometry's spheres (outer ones containing it, inner ones inside it) and the cover settings."""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np


@dataclass(frozen=True)
class SphereSettings:
    """Knobs of the cover (lengths [m])."""

    protrusion: float = 0.01  # eps: no outer sphere reaches farther outside the geometry
    max_spheres: int = 192  # outer spheres per geometry; eps grows until they suffice
    max_inner: int = 8  # inner spheres per geometry
    min_inner_radius: float = 0.01  # inner spheres smaller than this decide little
    max_candidates: int = 3000  # interior grid points tried as centres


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


__all__ = ["SphereSet", "SphereSettings", "mesh_triangles"]
