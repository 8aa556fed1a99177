"""Computing sphere covers of collision geometry (see `planner.collision.spheres`).

Imported only when a cover is not in the disk cache: trimesh and scipy take most of a
second to import, and a cached robot needs neither.
"""

from __future__ import annotations

import coal
import numba
import numpy as np
import scipy.sparse
import trimesh

from planner.collision.spheres import SphereSet, SphereSettings, mesh_triangles

# -- triangles ---------------------------------------------------------------------------


def split_triangles(triangles: np.ndarray, max_edge: float, max_count: int = 60000) -> np.ndarray:
    """Triangles (T, 3, 3) split at the midpoint of their longest edge until every edge <= max_edge.

    Splitting never changes the surface: the pieces cover the original exactly. If the
    result would exceed `max_count` triangles, the edge bound is relaxed.
    """
    tris = np.asarray(triangles, dtype=float)
    while True:
        edges = np.linalg.norm(tris[:, [1, 2, 0]] - tris, axis=2)  # edge k: vertex k -> k+1
        longest = edges.max(axis=1)
        long = longest > max_edge
        if not long.any():
            return tris
        if len(tris) + long.sum() > max_count:
            max_edge *= 1.5
            continue
        keep = tris[~long]
        t = tris[long]
        k = edges[long].argmax(axis=1)  # split edge k: vertices k and k+1
        idx = np.arange(len(t))
        a = t[idx, k]
        b = t[idx, (k + 1) % 3]
        c = t[idx, (k + 2) % 3]
        m = 0.5 * (a + b)
        first = np.stack([a, m, c], axis=1)
        second = np.stack([m, b, c], axis=1)
        tris = np.concatenate([keep, first, second])


def _box_mesh(half: np.ndarray) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=2.0 * np.asarray(half, dtype=float))


# -- depth ---------------------------------------------------------------------------------


class _Depth:
    """Distance to the surface of a closed reference volume, positive inside."""

    def __init__(self, mesh: trimesh.Trimesh, exact: bool):
        self.mesh = mesh
        self.exact = exact  # True: the mesh itself (watertight); False: its convex hull
        if not exact:
            hull = mesh.convex_hull
            self._normals = hull.face_normals
            self._offsets = np.einsum("ij,ij->i", hull.face_normals, hull.triangles[:, 0])
            self.mesh = hull

    def __call__(self, points: np.ndarray) -> np.ndarray:
        if not self.exact:  # a convex volume: the smallest distance to a face plane
            return (self._offsets[None, :] - points @ self._normals.T).min(axis=1)
        return trimesh.proximity.signed_distance(self.mesh, points)


def _grid_inside(depth: _Depth, pitch: float, max_points: int) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = depth.mesh.bounds
    while True:
        axes = [np.arange(lo[i] + pitch / 2, hi[i], pitch) for i in range(3)]
        n = np.prod([max(len(a), 1) for a in axes])
        if n <= 4 * max_points:
            break
        pitch *= 1.3
    axes = [a if len(a) else np.array([(lo[i] + hi[i]) / 2]) for i, a in enumerate(axes)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    d = depth(grid)
    inside = d > 0
    grid, d = grid[inside], d[inside]
    if len(grid) > max_points:
        keep = np.argsort(-d)[:max_points]  # the deepest: the best centres
        grid, d = grid[keep], d[keep]
    return grid, d


# -- the cover ---------------------------------------------------------------------------


@numba.njit(cache=True)
def _coverage(centres, reach, tris):  # pragma: no cover - compiled
    """CSR (indptr, indices) of the triangles each centre's sphere of radius reach contains."""
    C, T = centres.shape[0], tris.shape[0]
    centroid = np.empty((T, 3))
    circ = np.empty(T)
    for t in range(T):
        for k in range(3):
            centroid[t, k] = (tris[t, 0, k] + tris[t, 1, k] + tris[t, 2, k]) / 3.0
        m = 0.0
        for v in range(3):
            d = 0.0
            for k in range(3):
                d += (tris[t, v, k] - centroid[t, k]) ** 2
            m = max(m, d)
        circ[t] = np.sqrt(m)
    indptr = np.zeros(C + 1, dtype=np.int64)
    out = np.empty(16, dtype=np.int64)
    n = 0
    for c in range(C):
        r2 = reach[c] * reach[c]
        for t in range(T):
            d = 0.0
            for k in range(3):
                d += (centroid[t, k] - centres[c, k]) ** 2
            if np.sqrt(d) - circ[t] > reach[c]:
                continue
            inside = True
            for v in range(3):
                dv = 0.0
                for k in range(3):
                    dv += (tris[t, v, k] - centres[c, k]) ** 2
                if dv > r2:
                    inside = False
                    break
            if inside:
                if n == out.shape[0]:
                    grown = np.empty(2 * n, dtype=np.int64)
                    grown[:n] = out
                    out = grown
                out[n] = t
                n += 1
        indptr[c + 1] = n
    return indptr, out[:n]


def _max_vertex_distance(centres: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """(C, T): for each centre, the distance to the farthest vertex of each triangle."""
    return np.linalg.norm(tris[None] - centres[:, None, None, :], axis=3).max(axis=2)


def _greedy_cover(
    tris: np.ndarray, candidates: np.ndarray, depth: np.ndarray, eps: float, limit: int
) -> tuple[np.ndarray, np.ndarray] | None:
    """Spheres (centres, radii) covering every triangle, radius <= depth + eps; None past `limit`."""
    reach = np.maximum(depth, 0.0) + eps
    indptr, indices = _coverage(candidates, reach, tris)
    covers = scipy.sparse.csr_matrix(
        (np.ones(len(indices)), indices, indptr), shape=(len(candidates), len(tris))
    )
    if (np.asarray(covers.sum(axis=0)).ravel() == 0).any():
        return None
    area = np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1)
    weight = area + 1e-12
    uncovered = np.ones(len(tris), dtype=bool)
    chosen: list[int] = []
    while uncovered.any():
        if len(chosen) >= limit:
            return None
        k = int(np.argmax(covers @ (weight * uncovered)))
        chosen.append(k)
        uncovered[indices[indptr[k] : indptr[k + 1]]] = False
    # assign each triangle to the chosen sphere that reaches it with the least radius
    Dc = _max_vertex_distance(candidates[chosen], tris)
    Dc = np.where(covers[chosen].toarray() > 0, Dc, np.inf)
    owner = np.argmin(Dc, axis=0)
    radii = np.zeros(len(chosen))
    np.maximum.at(radii, owner, Dc[owner, np.arange(len(tris))])
    used = radii > 0
    return candidates[chosen][used], radii[used] * (1 + 1e-9) + 1e-9


def cover_triangles(
    triangles: np.ndarray, mesh: trimesh.Trimesh, settings: SphereSettings
) -> tuple[np.ndarray, np.ndarray, float, _Depth]:
    """Outer spheres (centres, radii, eps) containing every triangle (T, 3, 3) of `mesh`."""
    exact = bool(mesh.is_watertight and mesh.is_volume)
    depth = _Depth(mesh, exact)
    eps = settings.protrusion
    while True:
        tris = split_triangles(triangles, eps)
        grid, gd = _grid_inside(depth, eps, settings.max_candidates)
        centroids = tris.mean(axis=1)
        if len(centroids) > settings.max_candidates:
            centroids = centroids[:: int(np.ceil(len(centroids) / settings.max_candidates))]
        candidates = np.vstack([grid, centroids])
        cand_depth = np.concatenate([gd, np.zeros(len(centroids))])
        found = _greedy_cover(tris, candidates, cand_depth, eps, settings.max_spheres)
        if found is not None:
            return found[0], found[1], eps, depth
        eps *= 1.5


def _inner(depth: _Depth, settings: SphereSettings) -> tuple[np.ndarray, np.ndarray]:
    """Up to `max_inner` large spheres strictly inside a watertight mesh."""
    if not depth.exact:
        return np.zeros((0, 3)), np.zeros(0)
    pitch = max(settings.min_inner_radius / 2, 0.004)
    grid, d = _grid_inside(depth, pitch, settings.max_candidates)
    order = np.argsort(-d)
    centres: list[np.ndarray] = []
    radii: list[float] = []
    for i in order:
        r = 0.999 * d[i] - 1e-6  # strictly inside: below the depth, float-safe
        if r < settings.min_inner_radius or len(centres) >= settings.max_inner:
            break
        c = grid[i]
        if any(np.linalg.norm(c - cc) < max(rr, r) for cc, rr in zip(centres, radii, strict=True)):
            continue  # mostly inside one already chosen
        centres.append(c)
        radii.append(r)
    return np.array(centres).reshape(-1, 3), np.array(radii)


def _mesh_spheres(V: np.ndarray, F: np.ndarray, settings: SphereSettings) -> SphereSet:
    mesh = trimesh.Trimesh(V, F, process=True)
    triangles = np.asarray(V, dtype=float)[np.asarray(F)]  # the geometry as checked: all of it
    centres, radii, eps, depth = cover_triangles(triangles, mesh, settings)
    ic, ir = _inner(depth, settings)
    return SphereSet(centres, radii, ic, ir, eps)


# -- primitives ----------------------------------------------------------------------------


def _along_axis(half_length: float, radius: float, eps: float, cap: float) -> SphereSet:
    """Spheres on the z axis over [-h, h] covering a solid of `radius` around it (+ caps)."""
    n = max(1, int(np.ceil(2 * half_length / max(eps, 1e-3) / 2)))
    spacing = 2 * half_length / n
    z = -half_length + spacing * (np.arange(n) + 0.5)
    outer = float(np.hypot(radius, spacing / 2)) + cap
    centres = np.column_stack([np.zeros(n), np.zeros(n), z])
    return SphereSet(
        centres, np.full(n, outer * (1 + 1e-9)), np.zeros((0, 3)), np.zeros(0), outer - radius
    )


def _cylinder(radius: float, half_length: float, settings: SphereSettings) -> SphereSet:
    """Outer: spheres along the axis, each covering a slab; inner: radius-r spheres inside."""
    s = _along_axis(half_length, radius, max(settings.protrusion * 4, radius / 2), 0.0)
    inner_r = min(radius, half_length) * 0.999
    zs = np.linspace(
        -half_length + inner_r, half_length - inner_r, max(1, int(half_length / radius) + 1)
    )
    ic = np.column_stack([np.zeros(len(zs)), np.zeros(len(zs)), zs])
    return SphereSet(s.outer_centres, s.outer_radii, ic, np.full(len(zs), inner_r), s.protrusion)


def _capsule(radius: float, half_length: float, settings: SphereSettings) -> SphereSet:
    """A capsule: spheres of radius r + spacing/2 along its segment; inner spheres of radius r."""
    n = max(2, int(np.ceil(2 * half_length / max(settings.protrusion * 2, 1e-3))) + 1)
    z = np.linspace(-half_length, half_length, n)
    spacing = 2 * half_length / (n - 1) if n > 1 else 0.0
    c = np.column_stack([np.zeros(n), np.zeros(n), z])
    outer = (radius + spacing / 2) * (1 + 1e-9)
    return SphereSet(c, np.full(n, outer), c.copy(), np.full(n, 0.999 * radius), spacing / 2)


def spheres_of_geometry(
    geom: coal.CollisionGeometry, settings: SphereSettings | None = None
) -> SphereSet:
    """Outer and inner spheres of one coal geometry, in its frame (see the module docstring)."""
    settings = settings or SphereSettings()
    if isinstance(geom, coal.Sphere):
        r = float(geom.radius)
        c = np.zeros((1, 3))
        return SphereSet(c, np.array([r * (1 + 1e-9)]), c.copy(), np.array([0.999 * r]), 0.0)
    if isinstance(geom, coal.Capsule):
        return _capsule(float(geom.radius), float(geom.halfLength), settings)
    if isinstance(geom, coal.Cylinder):
        return _cylinder(float(geom.radius), float(geom.halfLength), settings)
    if isinstance(geom, coal.Box):
        m = _box_mesh(np.asarray(geom.halfSide))
        return _mesh_spheres(m.vertices, m.faces, settings)
    if isinstance(geom, coal.BVHModelBase):
        V, F = mesh_triangles(geom)
        return _mesh_spheres(V, F, settings)
    if isinstance(geom, coal.ConvexBase):
        V = np.asarray(geom.points(), dtype=float)
        hull = trimesh.Trimesh(V).convex_hull
        return _mesh_spheres(hull.vertices, hull.faces, settings)
    # anything else: one sphere around its bounding box (correct, if loose)
    g = geom.clone()
    g.computeLocalAABB()
    c = np.asarray(g.aabb_local.center(), dtype=float)[None, :]
    r = float(np.linalg.norm(np.asarray(g.aabb_local.max_) - c[0]))
    return SphereSet(c, np.array([r * (1 + 1e-9)]), np.zeros((0, 3)), np.zeros(0), r)


__all__ = ["cover_triangles", "spheres_of_geometry", "split_triangles"]
