"""Computing sphere covers of collision geometry (see `planner.collision.spheres`).

Imported only when a cover is not in the disk cache: trimesh and scipy take most of a
second to import, and a cached robot needs neither.
"""

from __future__ import annotations

import heapq

import coal
import numpy as np
import scipy.ndimage
import scipy.sparse
import scipy.spatial
import scipy.spatial.distance
import trimesh

from planner.collision.sphere_set import SphereSet, SphereSettings, mesh_triangles

# -- triangles ---------------------------------------------------------------------------


def split_triangles(triangles: np.ndarray, max_edge: float, max_count: int = 60000) -> np.ndarray:
    """Triangles (T, 3, 3) split at the midpoint of their longest edge until every edge <= max_edge.

    Splitting never changes the surface: the pieces cover the original exactly. If the
    result would exceed `max_count` triangles, the edge bound is relaxed.
    """
    tris = np.asarray(triangles, dtype=float)
    done: list[np.ndarray] = []  # pieces short enough: out of the loop
    total = len(tris)
    while len(tris):
        edges = np.linalg.norm(tris[:, [1, 2, 0]] - tris, axis=2)  # edge k: vertex k -> k+1
        long = edges.max(axis=1) > max_edge
        if total + long.sum() > max_count:
            max_edge *= 1.5
            continue
        done.append(tris[~long])
        t = tris[long]
        k = edges[long].argmax(axis=1)  # split edge k: vertices k and k+1
        idx = np.arange(len(t))
        a = t[idx, k]
        b = t[idx, (k + 1) % 3]
        c = t[idx, (k + 2) % 3]
        m = 0.5 * (a + b)
        total += len(t)
        tris = np.concatenate([np.stack([a, m, c], axis=1), np.stack([m, b, c], axis=1)])
    return np.concatenate(done) if done else np.zeros((0, 3, 3))


# -- depth ---------------------------------------------------------------------------------


def _signed_distance(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Distance of each point (N, 3) to the closed surface `tris` (T, 3, 3): positive inside.

    The distance is the smallest point-triangle distance (the closest point by the
    regions of Ericson, Real-Time Collision Detection 5.1.5); inside is decided by the
    winding number (the sum of the triangles' solid angles, Van Oosterom and Strackee
    1983): 4 pi inside a closed surface, 0 outside. Vectorised over the triangles, one
    point at a time: it serves the few candidate centres of inner spheres.
    """
    A, B, C = tris[:, 0], tris[:, 1], tris[:, 2]
    AB, AC = B - A, C - A
    out = np.empty(len(points))
    dot = np.einsum
    for i, p in enumerate(points):
        AP, BP, CP = p - A, p - B, p - C
        d1, d2 = dot("ij,ij->i", AB, AP), dot("ij,ij->i", AC, AP)
        d3, d4 = dot("ij,ij->i", AB, BP), dot("ij,ij->i", AC, BP)
        d5, d6 = dot("ij,ij->i", AB, CP), dot("ij,ij->i", AC, CP)
        vc, vb, va = d1 * d4 - d3 * d2, d5 * d2 - d1 * d6, d3 * d6 - d5 * d4
        with np.errstate(divide="ignore", invalid="ignore"):
            den = 1.0 / (va + vb + vc)
            v, w = vb * den, vc * den  # inside the face
            e_ab = d1 / (d1 - d3)
            e_ac = d2 / (d2 - d6)
            e_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        Q = A + AB * v[:, None] + AC * w[:, None]
        regions = [  # Ericson's order: the first that holds decides
            ((d1 <= 0) & (d2 <= 0), A),
            ((d3 >= 0) & (d4 <= d3), B),
            ((vc <= 0) & (d1 >= 0) & (d3 <= 0), A + AB * e_ab[:, None]),
            ((d6 >= 0) & (d5 <= d6), C),
            ((vb <= 0) & (d2 >= 0) & (d6 <= 0), A + AC * e_ac[:, None]),
            ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), B + (C - B) * e_bc[:, None]),
        ]
        decided = np.zeros(len(tris), dtype=bool)
        for cond, q in regions:
            take = cond & ~decided
            Q[take] = q[take]
            decided |= take
        best = float(np.sqrt(np.min(np.einsum("ij,ij->i", p - Q, p - Q))))
        ra, rb, rc = -AP, -BP, -CP
        la, lb, lc = (np.linalg.norm(x, axis=1) for x in (ra, rb, rc))
        num = dot("ij,ij->i", ra, np.cross(rb, rc))
        den = la * lb * lc + dot("ij,ij->i", ra, rb) * lc
        den += dot("ij,ij->i", rb, rc) * la + dot("ij,ij->i", rc, ra) * lb
        wind = float(np.sum(2.0 * np.arctan2(num, den)))
        out[i] = best if abs(wind) > 2.0 * np.pi else -best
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

    def _voxel_depth(self, pitch: float) -> tuple[np.ndarray, np.ndarray]:
        """Interior voxel centres of the closed mesh and their depths (Euclidean transform)."""
        lo, hi = self.mesh.bounds
        while np.prod(np.ceil((hi - lo) / pitch) + 3) > 1e6:
            pitch *= 1.3
        origin = lo - pitch
        shape = tuple(int(v) for v in np.ceil((hi - lo) / pitch) + 3)
        surface = np.zeros(shape, dtype=bool)
        # vertices at most half a voxel apart mark every voxel the surface crosses
        pts = split_triangles(self._tris, pitch / 2, max_count=500_000).reshape(-1, 3)
        idx = np.clip(np.floor((pts - origin) / pitch).astype(int), 0, np.array(shape) - 1)
        surface[idx[:, 0], idx[:, 1], idx[:, 2]] = True
        # a shell of sample voxels can leak where the surface only grazes a voxel: close
        # it by one voxel before filling (the depth is an estimate either way)
        shell = scipy.ndimage.binary_dilation(surface)
        solid = scipy.ndimage.binary_fill_holes(shell)
        inside = solid & ~shell
        depth = scipy.ndimage.distance_transform_edt(solid) * pitch - pitch  # about a voxel
        return origin + (np.argwhere(inside) + 0.5) * pitch, depth[inside]

    def estimate(self, pitch: float, max_points: int) -> tuple[np.ndarray, np.ndarray]:
        """(interior grid points (M, 3), approximate depths (M,)) at about `pitch` spacing."""
        lo, hi = self.mesh.bounds
        if not self.watertight:  # a convex volume: exact depths of a grid, no voxels
            while np.prod(np.ceil((hi - lo) / pitch)) > 4 * max_points:
                pitch *= 1.2
            n = np.ceil((hi - lo) / pitch).astype(int)
            axes = [lo[i] + (hi[i] - lo[i]) * (np.arange(n[i]) + 0.5) / n[i] for i in range(3)]
            grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
            d = self.exact(grid)
        else:
            grid, d = self._voxel_depth(pitch)
        keep = d > 0
        grid, d = grid[keep], d[keep]
        if len(grid) > max_points:  # thin out evenly: shallow centres cover edges and corners
            keep = np.linspace(0, len(grid) - 1, max_points).astype(int)
            grid, d = grid[keep], d[keep]
        return grid, d


# -- the cover ---------------------------------------------------------------------------


class _Patches:
    """Triangles (T, 3, 3) grouped into small patches, each with a ball that contains it.

    Triangles whose centroids share a grid cell of size `cell` form one patch, with a
    point on its surface (the centroid of one of its triangles, `surface`; `own`: its
    distance to the patch's farthest vertex) and a ball (`centre`, `radius`) that
    contains it. The cover is computed over a few thousand patches instead of up to
    tens of thousands of triangles (finely tessellated meshes).
    The triangles of a patch of radius above `widest` become patches of their own.
    """

    def __init__(self, tris: np.ndarray, cell: float, widest: float):
        self.tris = tris
        centroids = tris.mean(axis=1)
        ijk = np.floor((centroids - centroids.min(axis=0)) / cell).astype(np.int64)
        dims = ijk.max(axis=0) + 1
        key = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
        _, first, of = np.unique(key, return_index=True, return_inverse=True)
        of = of.ravel()
        centre = centroids[first]
        radius = np.zeros(len(first))
        np.maximum.at(radius, of, self._far(np.arange(len(tris)), centre[of]))
        narrow = radius <= widest
        if not narrow.all():
            alone = ~narrow[of]  # triangles of wide patches
            renumber = np.cumsum(narrow) - 1
            of = np.where(alone, 0, renumber[of])
            of[alone] = int(narrow.sum()) + np.arange(int(alone.sum()))
            own = self._far(np.flatnonzero(alone), centroids[alone])
            centre = np.vstack([centre[narrow], centroids[alone]])
            radius = np.concatenate([radius[narrow], own])
        self.of = of
        self.surface, self.own = centre, radius  # a surface point, its farthest vertex
        # each patch's vertices, grouped by patch: the exact containment test
        owner = np.repeat(of, 3)
        order = np.argsort(owner, kind="stable")
        self.vertices = np.ascontiguousarray(tris.reshape(-1, 3)[order])
        self.start = np.searchsorted(owner[order], np.arange(len(centre) + 1))
        # the ball tested first: about the middle of the patch's bounding box
        lo, hi = np.full((len(centre), 3), np.inf), np.full((len(centre), 3), -np.inf)
        np.minimum.at(lo, owner, tris.reshape(-1, 3))
        np.maximum.at(hi, owner, tris.reshape(-1, 3))
        self.centre = 0.5 * (lo + hi)
        self.radius = np.zeros(len(centre))
        gap = np.linalg.norm(tris.reshape(-1, 3) - self.centre[owner], axis=1)
        np.maximum.at(self.radius, owner, gap)

    def _far(self, t: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Distance from points[k] to the farthest vertex of triangle t[k]."""
        return np.linalg.norm(self.tris[t] - points[:, None], axis=2).max(axis=1)

    def holds(self, points: np.ndarray, reach: np.ndarray, patch: np.ndarray) -> np.ndarray:
        """For pairs k, whether the ball (points[k], reach[k]) holds every vertex of patch[k]."""
        out = np.zeros(len(patch), dtype=bool)
        count = self.start[patch + 1] - self.start[patch]
        ends = np.cumsum(count)
        step = 0
        while step < len(patch):  # about a million vertices at a time
            stop = int(np.searchsorted(ends, ends[step] - count[step] + 1_000_000, "right"))
            stop = max(stop, step + 1)
            k = np.arange(step, stop)
            n = count[k]
            pair = np.repeat(np.arange(len(k)), n)
            offset = np.arange(len(pair)) - np.repeat(np.cumsum(n) - n, n)
            v = self.vertices[self.start[patch[k]][pair] + offset]
            d2 = np.einsum("ij,ij->i", v - points[k][pair], v - points[k][pair])
            worst = np.zeros(len(k))
            np.maximum.at(worst, pair, d2)
            out[k] = worst <= reach[k] ** 2
            step = stop
        return out


def _coverage(
    candidates: np.ndarray, reach: np.ndarray, patches: _Patches, *, exact: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols): candidate row's sphere of radius reach[row] contains patch col.

    Candidates that reach far are tested against every patch (in chunks of about 32 MB
    of distances), those that reach about a patch's size through a k-d tree. The patch's
    ball decides most pairs (inside the sphere: yes; out of its reach: no), its vertices
    the rest (with `exact`; else only the balls count).
    """
    centre, radius = patches.centre, patches.radius
    found = []
    if len(candidates) and reach.max() <= 4 * radius.max():
        near = scipy.spatial.cKDTree(candidates).sparse_distance_matrix(
            scipy.spatial.cKDTree(centre), float(reach.max() + radius.max()), output_type="ndarray"
        )
        found.append((near["i"].astype(np.int64), near["j"].astype(np.int64), near["v"]))
    else:
        chunk = max(1, 4_000_000 // max(1, len(centre)))
        for s in range(0, len(candidates), chunk):
            d = scipy.spatial.distance.cdist(candidates[s : s + chunk], centre)
            r, c = np.nonzero(d - radius[None, :] <= reach[s : s + chunk, None])
            found.append((r + s, c, d[r, c]))
    rows, cols = [np.zeros(0, dtype=np.int64)], [np.zeros(0, dtype=np.int64)]
    for r, c, d in found:
        sure = d + radius[c] <= reach[r]
        maybe = np.flatnonzero(~sure & (d - radius[c] <= reach[r]) & exact)
        ok = maybe[patches.holds(candidates[r[maybe]], reach[r[maybe]], c[maybe])]
        rows += [r[sure], r[ok]]
        cols += [c[sure], c[ok]]
    return np.concatenate(rows), np.concatenate(cols)


def _lazy_greedy(covers: scipy.sparse.csr_matrix, weight: np.ndarray, limit: int) -> list | None:
    """Greedy weighted set cover (Chvatal 1979), gains re-evaluated lazily.

    A candidate's gain only shrinks as elements get covered (it is submodular), so a
    popped candidate whose fresh gain still beats every stale one is the greedy choice
    (Minoux 1978). None if more than `limit` sets would be needed.
    """
    indptr, indices = covers.indptr, covers.indices
    uncovered = np.ones(covers.shape[1], dtype=bool)
    gain = np.asarray(covers @ weight).ravel()
    heap = [(-g, k) for k, g in enumerate(gain) if g > 0]
    heapq.heapify(heap)
    chosen: list[int] = []
    left = covers.shape[1]
    while left:
        if len(chosen) >= limit or not heap:
            return None
        _, k = heapq.heappop(heap)
        row = indices[indptr[k] : indptr[k + 1]]
        row = row[uncovered[row]]
        fresh = float(weight[row].sum())
        if fresh <= 0.0:
            continue
        if heap and fresh < -heap[0][0]:
            heapq.heappush(heap, (-fresh, k))
            continue
        chosen.append(k)
        left -= len(row)
        uncovered[row] = False
    return chosen


def _greedy_cover(
    tris: np.ndarray, candidates: np.ndarray, depth: np.ndarray, eps: float, limit: int
) -> tuple[np.ndarray, np.ndarray] | None:
    """Spheres (centres, radii) covering every triangle, radius <= depth + eps.

    A candidate may cover a patch (`_Patches`) when its sphere of radius depth + eps
    holds the patch's vertices. Patches no interior candidate covers (thin parts, edges)
    add their own centres as candidates (depth 0: on the surface; each reaches its own
    patch). The chosen spheres' radii are then measured on the triangles themselves:
    each triangle goes to the nearest chosen sphere that covers its patch, and each
    sphere's radius is its farthest vertex. None if more than `limit` spheres are needed.
    """
    patches = _Patches(tris, 0.5 * eps, eps)
    centre = patches.centre
    most = max(200, 6_000_000 // len(centre))  # bounds the candidate-patch pairs
    if len(candidates) > most:  # thin out evenly, as `_Depth.estimate` does
        keep = np.linspace(0, len(candidates) - 1, most).astype(int)
        candidates, depth = candidates[keep], depth[keep]
    reach = np.maximum(depth, 0.0) + eps
    rows, cols = _coverage(candidates, reach, patches)
    alone = np.flatnonzero(np.bincount(cols, minlength=len(centre)) == 0)
    if len(alone):
        own = np.maximum(patches.own[alone], eps)  # each reaches its own patch
        r2, c2 = _coverage(patches.surface[alone], own, patches, exact=False)
        r2, c2 = np.append(r2, np.arange(len(alone))), np.append(c2, alone)  # its own
        rows, cols = np.concatenate([rows, r2 + len(candidates)]), np.concatenate([cols, c2])
        candidates = np.vstack([candidates, patches.surface[alone]])
        reach = np.concatenate([reach, own])
    covers = scipy.sparse.csr_matrix(
        (np.ones(len(rows)), (rows, cols)), shape=(len(candidates), len(centre))
    )
    covers.data[:] = 1.0  # a pair found twice counts once
    area = np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1)
    weight = np.bincount(patches.of, weights=area, minlength=len(centre)) + 1e-12
    chosen = _lazy_greedy(covers, weight, limit)
    if chosen is None:
        return None
    C = candidates[chosen]
    need = scipy.spatial.distance.cdist(C, centre)
    need[covers[chosen].toarray() == 0] = np.inf
    owner = np.argmin(need, axis=0)[patches.of]  # per triangle
    far = patches._far(np.arange(len(tris)), C[owner])
    radii = np.zeros(len(chosen))
    np.maximum.at(radii, owner, far)
    used = radii > 0
    return C[used], radii[used] * (1 + 1e-9) + 1e-9


def cover_triangles(
    triangles: np.ndarray, mesh: trimesh.Trimesh, settings: SphereSettings
) -> tuple[np.ndarray, np.ndarray, float, _Depth]:
    """Outer spheres (centres, radii, eps) containing every triangle (T, 3, 3) of `mesh`."""
    exact = bool(mesh.is_watertight and mesh.is_volume)
    depth = _Depth(mesh, exact)
    eps = settings.protrusion
    while True:
        tris = split_triangles(triangles, eps)  # patches of such pieces stay small
        grid, gd = depth.estimate(eps, settings.max_candidates)
        found = _greedy_cover(tris, grid, gd, eps, settings.max_spheres)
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
