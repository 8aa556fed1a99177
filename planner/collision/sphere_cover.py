"""Computing sphere covers of collision geometry (see `planner.collision.spheres`).

Imported only when a cover is not in the disk cache: trimesh and scipy take most of a
second to import, and a cached robot needs neither.
"""

from __future__ import annotations

import coal
import numpy as np
import scipy.ndimage
import scipy.sparse
import scipy.spatial
import trimesh

from planner.collision.jit import compiled
from planner.collision.sphere_set import SphereSet, SphereSettings, mesh_triangles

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


# -- depth ---------------------------------------------------------------------------------


@compiled
def _signed_distance(points, tris):  # pragma: no cover - compiled
    """Distance of each point to the closed surface `tris` (T, 3, 3): positive inside.

    The distance is the smallest point-triangle distance (the closest point by the
    regions of Ericson, Real-Time Collision Detection 5.1.5); inside is decided by the
    winding number (the sum of the triangles' solid angles, Van Oosterom and Strackee
    1983): 4 pi inside a closed surface, 0 outside. Scalar arithmetic only: numba would
    allocate for every vector expression.
    """
    out = np.empty(points.shape[0])
    for i in range(points.shape[0]):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        best = np.inf
        wind = 0.0
        for t in range(tris.shape[0]):
            ax, ay, az = tris[t, 0, 0], tris[t, 0, 1], tris[t, 0, 2]
            bx, by, bz = tris[t, 1, 0], tris[t, 1, 1], tris[t, 1, 2]
            cx, cy, cz = tris[t, 2, 0], tris[t, 2, 1], tris[t, 2, 2]
            abx, aby, abz = bx - ax, by - ay, bz - az
            acx, acy, acz = cx - ax, cy - ay, cz - az
            apx, apy, apz = px - ax, py - ay, pz - az
            d1 = abx * apx + aby * apy + abz * apz
            d2 = acx * apx + acy * apy + acz * apz
            bpx, bpy, bpz = px - bx, py - by, pz - bz
            d3 = abx * bpx + aby * bpy + abz * bpz
            d4 = acx * bpx + acy * bpy + acz * bpz
            cpx, cpy, cpz = px - cx, py - cy, pz - cz
            d5 = abx * cpx + aby * cpy + abz * cpz
            d6 = acx * cpx + acy * cpy + acz * cpz
            vc = d1 * d4 - d3 * d2
            vb = d5 * d2 - d1 * d6
            va = d3 * d6 - d5 * d4
            if d1 <= 0.0 and d2 <= 0.0:
                qx, qy, qz = ax, ay, az
            elif d3 >= 0.0 and d4 <= d3:
                qx, qy, qz = bx, by, bz
            elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
                v = d1 / (d1 - d3)
                qx, qy, qz = ax + v * abx, ay + v * aby, az + v * abz
            elif d6 >= 0.0 and d5 <= d6:
                qx, qy, qz = cx, cy, cz
            elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
                w = d2 / (d2 - d6)
                qx, qy, qz = ax + w * acx, ay + w * acy, az + w * acz
            elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
                w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
                qx, qy, qz = bx + w * (cx - bx), by + w * (cy - by), bz + w * (cz - bz)
            else:
                den = 1.0 / (va + vb + vc)
                v, w = vb * den, vc * den
                qx = ax + abx * v + acx * w
                qy = ay + aby * v + acy * w
                qz = az + abz * v + acz * w
            dx, dy, dz = px - qx, py - qy, pz - qz
            best = min(best, dx * dx + dy * dy + dz * dz)
            rax, ray, raz = -apx, -apy, -apz
            rbx, rby, rbz = -bpx, -bpy, -bpz
            rcx, rcy, rcz = -cpx, -cpy, -cpz
            la = np.sqrt(rax * rax + ray * ray + raz * raz)
            lb = np.sqrt(rbx * rbx + rby * rby + rbz * rbz)
            lc = np.sqrt(rcx * rcx + rcy * rcy + rcz * rcz)
            num = rax * (rby * rcz - rbz * rcy) - ray * (rbx * rcz - rbz * rcx)
            num += raz * (rbx * rcy - rby * rcx)
            den = la * lb * lc + (rax * rbx + ray * rby + raz * rbz) * lc
            den += (rbx * rcx + rby * rcy + rbz * rcz) * la + (
                rcx * rax + rcy * ray + rcz * raz
            ) * lb
            wind += 2.0 * np.arctan2(num, den)
        d = np.sqrt(best)
        out[i] = d if abs(wind) > 2.0 * np.pi else -d
    return out


class _Depth:
    """Distances to the surface of a closed reference volume, positive inside.

    `estimate(pitch)` gives interior grid points with their approximate depth, from a
    voxelised volume (surface voxels, filled, Euclidean distance transform): good to
    about a voxel, which is all the cover needs (its correctness does not depend on the
    depth, only how tight it is). `exact(points)` is exact (point-triangle distances and
    the winding number), for the few inner-sphere centres whose radius must be right.
    """

    def __init__(self, mesh: trimesh.Trimesh, exact: bool):
        self.watertight = exact  # True: the mesh itself; False: its convex hull instead
        if not exact:
            mesh = mesh.convex_hull
            self._normals = mesh.face_normals
            self._offsets = np.einsum("ij,ij->i", mesh.face_normals, mesh.triangles[:, 0])
        self.mesh = mesh
        self._tris = np.ascontiguousarray(mesh.triangles, dtype=float)

    def exact(self, points: np.ndarray) -> np.ndarray:
        """Exact signed distances (positive inside) of points (N, 3)."""
        points = np.ascontiguousarray(points, dtype=float)
        if not self.watertight:  # a convex volume: the smallest distance to a face plane
            return (self._offsets[None, :] - points @ self._normals.T).min(axis=1)
        return _signed_distance(points, self._tris)

    def estimate(self, pitch: float, max_points: int) -> tuple[np.ndarray, np.ndarray]:
        """(interior grid points (M, 3), approximate depths (M,)) at about `pitch` spacing."""
        lo, hi = self.mesh.bounds
        while np.prod(np.ceil((hi - lo) / pitch) + 3) > 2e6:
            pitch *= 1.3
        origin = lo - pitch
        shape = tuple(int(v) for v in np.ceil((hi - lo) / pitch) + 3)
        surface = np.zeros(shape, dtype=bool)
        pts = split_triangles(self._tris, pitch / 2).reshape(-1, 3)
        idx = np.clip(np.floor((pts - origin) / pitch).astype(int), 0, np.array(shape) - 1)
        surface[idx[:, 0], idx[:, 1], idx[:, 2]] = True
        # a shell of sample voxels can leak where the surface only grazes a voxel: close
        # it by one voxel before filling (the depth is an estimate either way)
        shell = scipy.ndimage.binary_dilation(surface)
        solid = scipy.ndimage.binary_fill_holes(shell)
        inside = solid & ~shell
        depth = scipy.ndimage.distance_transform_edt(solid) * pitch - pitch  # about a voxel
        ijk = np.argwhere(inside)
        grid = origin + (ijk + 0.5) * pitch
        d = depth[inside]
        if not self.watertight:
            d = self.exact(grid)  # exact and cheap for a convex volume
        keep = d > 0
        grid, d = grid[keep], d[keep]
        if len(grid) > max_points:  # thin out evenly: shallow centres cover edges and corners
            keep = np.linspace(0, len(grid) - 1, max_points).astype(int)
            grid, d = grid[keep], d[keep]
        return grid, d


# -- the cover ---------------------------------------------------------------------------


@compiled
def _filter_inside(centres, reach, tris, indptr, indices):  # pragma: no cover - compiled
    """Keep, of each centre's candidate triangles (CSR), those its sphere of `reach` contains."""
    keep = np.zeros(indices.shape[0], dtype=np.bool_)
    for c in range(centres.shape[0]):
        r2 = reach[c] * reach[c]
        for i in range(indptr[c], indptr[c + 1]):
            t = indices[i]
            inside = True
            for v in range(3):
                dx = tris[t, v, 0] - centres[c, 0]
                dy = tris[t, v, 1] - centres[c, 1]
                dz = tris[t, v, 2] - centres[c, 2]
                if dx * dx + dy * dy + dz * dz > r2:
                    inside = False
                    break
            keep[i] = inside
    return keep


def _coverage(centres: np.ndarray, reach: np.ndarray, tris: np.ndarray):
    """CSR (indptr, indices) of the triangles each centre's sphere of radius reach contains.

    A k-d tree of the triangle centroids gives the candidates (centroid within reach plus
    the largest circumradius); the exact test keeps those whose three vertices are inside.
    """
    centroids = tris.mean(axis=1)
    circ = np.linalg.norm(tris - centroids[:, None], axis=2).max()
    lists = scipy.spatial.cKDTree(centroids).query_ball_point(
        centres, reach + circ, return_sorted=False
    )
    lengths = np.array([len(x) for x in lists], dtype=np.int64)
    indptr = np.concatenate([[0], np.cumsum(lengths)])
    indices = (
        np.concatenate([np.asarray(x, dtype=np.int64) for x in lists])
        if len(lists)
        else np.zeros(0, dtype=np.int64)
    )
    keep = _filter_inside(centres, reach, np.ascontiguousarray(tris), indptr, indices)
    kept = np.concatenate([[0], np.cumsum(keep)])
    return kept[indptr], indices[keep]


def _max_vertex_distance(centres: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """(C, T): for each centre, the distance to the farthest vertex of each triangle."""
    return np.linalg.norm(tris[None] - centres[:, None, None, :], axis=3).max(axis=2)


def _greedy_cover(
    tris: np.ndarray, candidates: np.ndarray, depth: np.ndarray, eps: float, limit: int
) -> tuple[np.ndarray, np.ndarray] | None:
    """Spheres (centres, radii) covering every triangle, radius <= depth + eps.

    None if more than `limit` spheres would be needed.
    """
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
        grid, gd = depth.estimate(eps, settings.max_candidates)
        centroids = tris.mean(axis=1)  # all of them: every triangle can then be covered
        candidates = np.vstack([grid, centroids])
        cand_depth = np.concatenate([gd, np.zeros(len(centroids))])
        found = _greedy_cover(tris, candidates, cand_depth, eps, settings.max_spheres)
        if found is not None:
            return found[0], found[1], eps, depth
        eps *= 1.5


def _inner(depth: _Depth, settings: SphereSettings) -> tuple[np.ndarray, np.ndarray]:
    """Up to `max_inner` large spheres strictly inside a watertight mesh.

    Candidates come from the voxel estimate; each chosen one's radius is its exact
    distance to the surface (and it must be inside by the winding number).
    """
    if not depth.watertight:
        return np.zeros((0, 3)), np.zeros(0)
    pitch = max(settings.min_inner_radius * 0.6, 0.006)
    grid, d = depth.estimate(pitch, settings.max_candidates)
    order = np.argsort(-d)[: 20 * settings.max_inner]
    grid = grid[order]
    exact = depth.exact(grid)  # positive inside
    centres: list[np.ndarray] = []
    radii: list[float] = []
    for i in np.argsort(-exact):
        r = 0.999 * exact[i] - 1e-6  # strictly inside: below the exact depth, float-safe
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


def _solid_box(
    lo: np.ndarray, hi: np.ndarray, settings: SphereSettings, *, inner: bool
) -> SphereSet:
    """A solid box [lo, hi] as cells, each inside the sphere through its corners.

    The exact check treats a box as a solid, so its interior must be covered too, not
    only its faces. Inner spheres (with `inner`): the largest inscribed balls along the
    longest axis.
    """
    size = np.maximum(hi - lo, 1e-9)
    cell = max(2.0 * settings.protrusion, size.min())
    while np.prod(np.ceil(size / cell)) > settings.max_spheres:
        cell *= 1.2
    n = np.ceil(size / cell).astype(int)
    steps = size / n
    axes = [lo[i] + steps[i] * (np.arange(n[i]) + 0.5) for i in range(3)]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    radius = 0.5 * float(np.linalg.norm(steps)) * (1 + 1e-9) + 1e-12
    radii = np.full(len(centres), radius)
    eps = radius - 0.5 * float(steps.min())
    if not inner:
        return SphereSet(centres, radii, np.zeros((0, 3)), np.zeros(0), eps)
    r_in = 0.5 * float(size.min()) * 0.999
    k = int(np.argmax(size))
    count = max(1, min(settings.max_inner, int(size[k] / max(2 * r_in, 1e-9))))
    along = (
        np.linspace(lo[k] + r_in, hi[k] - r_in, count)
        if size[k] > 2 * r_in
        else [0.5 * (lo[k] + hi[k])]
    )
    ic = np.tile(0.5 * (lo + hi), (len(along), 1))
    ic[:, k] = along
    return SphereSet(centres, radii, ic, np.full(len(ic), r_in), eps)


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
        h = np.asarray(geom.halfSide, dtype=float)
        return _solid_box(-h, h, settings, inner=True)
    if isinstance(geom, coal.BVHModelBase):
        V, F = mesh_triangles(geom)
        return _mesh_spheres(V, F, settings)
    if isinstance(geom, coal.ConvexBase):  # a solid: its bounding box's cells contain it
        V = np.asarray(geom.points(), dtype=float)
        return _solid_box(V.min(axis=0), V.max(axis=0), settings, inner=False)
    # anything else: one sphere around its bounding box (correct, if loose)
    g = geom.clone()
    g.computeLocalAABB()
    c = np.asarray(g.aabb_local.center(), dtype=float)[None, :]
    r = float(np.linalg.norm(np.asarray(g.aabb_local.max_) - c[0]))
    return SphereSet(c, np.array([r * (1 + 1e-9)]), np.zeros((0, 3)), np.zeros(0), r)


__all__ = ["cover_triangles", "spheres_of_geometry", "split_triangles"]
