"""Compiled kernels of the sphere hierarchy: forward kinematics, sphere distances, decisions.

numba-compiled and cached on disk under a stamp of every compiled source
(`planner.collision.jit`); `HierarchicalChecker` loads them before any timed call. The
arrays, packed by `planner.collision.hierarchy`, have named columns (the constants below):

- joints `jf` (J, JF_COLUMNS) float: placement rotation (9, row-major), translation (3),
  axis (3); `ji` (J, 3) int: parent joint, kind (ROOT, REVOLUTE, PRISMATIC), index in q;
- spheres `sp` (S + Gr + G + I, 5): centre in its joint's frame (3), radius, joint. Rows:
  the S outer spheres sorted by group, the Gr groups' enclosing spheres, the G
  geometries' bounding spheres, the I inner spheres. `ix` int: S, Gr, G, I, then the
  sphere starts per group (Gr + 1), the group starts per geometry (G + 1), the inner
  sphere starts per geometry (G + 1);
- obstacles `of` (K, OF_COLUMNS): rotation (9), translation (3), size (3: box half
  extents, sphere (r, 0, 0), cylinder (r, half length, 0)), world box lo (3), hi (3),
  and for a distance grid its lower corner in the obstacle frame (3), cell side, cells
  per axis (3), start in `og`, start of its proof grid in `og` (-1: none); `ot` (K,)
  kind BOX, SPHERE, CYLINDER, BOUNDED (only its world box is known), GRID (occupied
  voxels: `og` float32 holds every grid's distances, flattened x-major);
- pairs `pr` (P, 4) int: geometry a, b (a geometry, or an obstacle), 1 if b is an
  obstacle, 1 if an inner sphere of a overlapping b proves a collision;
- scratch `wf` float and `wb` bool, sized by `scratch_sizes`: joint frames, then world
  centres placed on demand (bounding spheres, groups, spheres); `wb` marks the
  geometries whose groups and the groups whose spheres are placed. A call allocates
  nothing.

Distances are signed: negative where spheres overlap. A pair's bound is a lower bound on
the distance of its geometries, because the outer spheres contain them.
"""

from __future__ import annotations

import numpy as np

from planner.collision import callback
from planner.collision.jit import compiled

# obstacle kinds (`ot`)
BOX, SPHERE, CYLINDER, BOUNDED, GRID = 0, 1, 2, 3, 4
# columns of `of`
OF_ROTATION, OF_TRANSLATION, OF_SIZE, OF_BOX_LO, OF_BOX_HI = 0, 9, 12, 15, 18
OF_GRID_CORNER, OF_GRID_CELL, OF_GRID_DIMS, OF_GRID_START, OF_PROOF_START = 21, 24, 25, 28, 29
OF_COLUMNS = 30
# joint kinds and columns of `jf`, `ji`
ROOT, REVOLUTE, PRISMATIC = 0, 1, 2
JF_ROTATION, JF_TRANSLATION, JF_AXIS, JF_COLUMNS = 0, 9, 12, 15
JI_PARENT, JI_KIND, JI_INDEX = 0, 1, 2
# columns of a sphere row of `sp`, and the header of `ix`
RADIUS, JOINT = 3, 4
IX_OUTER, IX_GROUPS, IX_GEOMETRIES, IX_INNER, IX_RUNS = 0, 1, 2, 3, 4
# columns of `pr`
PR_A, PR_B, PR_OBSTACLE, PR_PROOF = 0, 1, 2, 3
# verdicts
FREE, UNDECIDED, COLLIDES = 1, 0, -1
PROVEN = 1e-12  # [m] a bound above this proves a pair apart
NO_STATE_BUDGET = np.iinfo(np.int64).max  # `certify_motion` without budgets


def no_exact_budget() -> np.ndarray:
    """`certify_motion`'s `left` without an exact-query budget (writable: one array type)."""
    return np.full(1, np.iinfo(np.int64).max, dtype=np.int64)


HALF_DIAGONAL = 0.5 * np.sqrt(3.0)  # of a unit cube


def scratch_sizes(J: int, S: int, Gr: int, G: int) -> tuple[int, int]:
    """Sizes of the float and bool scratch arrays for J joints and S, Gr, G spheres."""
    return J * 12 + 3 * (G + Gr + S), G + Gr


# -- forward kinematics ------------------------------------------------------------------


@compiled(inline="always")
def _rodrigues(ax, ay, az, angle, R):  # pragma: no cover - compiled
    c, s = np.cos(angle), np.sin(angle)
    v = 1.0 - c
    R[0, 0] = c + ax * ax * v
    R[0, 1] = ax * ay * v - az * s
    R[0, 2] = ax * az * v + ay * s
    R[1, 0] = ay * ax * v + az * s
    R[1, 1] = c + ay * ay * v
    R[1, 2] = ay * az * v - ax * s
    R[2, 0] = az * ax * v - ay * s
    R[2, 1] = az * ay * v + ax * s
    R[2, 2] = c + az * az * v


@compiled
def forward_kinematics(q, jf, ji, Rw, tw):  # pragma: no cover - compiled
    """World rotation Rw (J, 3, 3) and translation tw (J, 3) of every joint frame at q."""
    J = jf.shape[0]
    Rm = np.empty((3, 3))
    M = np.empty((3, 3))
    for j in range(J):
        parent, kind, iq = ji[j, JI_PARENT], ji[j, JI_KIND], ji[j, JI_INDEX]
        if kind == ROOT:
            for a in range(3):
                tw[j, a] = 0.0
                for b in range(3):
                    Rw[j, a, b] = 1.0 if a == b else 0.0
            continue
        P = jf[j]
        for a in range(3):  # T_parent * placement
            acc = tw[parent, a]
            for b in range(3):
                acc += Rw[parent, a, b] * P[JF_TRANSLATION + b]
            tw[j, a] = acc
            for b in range(3):
                acc = 0.0
                for k in range(3):
                    acc += Rw[parent, a, k] * P[JF_ROTATION + 3 * k + b]
                Rm[a, b] = acc
        ax, ay, az = P[JF_AXIS], P[JF_AXIS + 1], P[JF_AXIS + 2]
        if kind == REVOLUTE:
            _rodrigues(ax, ay, az, q[iq], M)
            for a in range(3):
                for b in range(3):
                    Rw[j, a, b] = Rm[a, 0] * M[0, b] + Rm[a, 1] * M[1, b] + Rm[a, 2] * M[2, b]
        else:  # prismatic: translate along the axis, in the joint frame
            d = q[iq]
            for a in range(3):
                tw[j, a] += d * (Rm[a, 0] * ax + Rm[a, 1] * ay + Rm[a, 2] * az)
                for b in range(3):
                    Rw[j, a, b] = Rm[a, b]


@compiled(inline="always")
def _placed(sp, r, Rw, tw):  # pragma: no cover - compiled
    """The world centre (x, y, z) of sphere row r of `sp` (fixed to its joint)."""
    j = int(sp[r, JOINT])
    x, y, z = sp[r, 0], sp[r, 1], sp[r, 2]
    return (
        Rw[j, 0, 0] * x + Rw[j, 0, 1] * y + Rw[j, 0, 2] * z + tw[j, 0],
        Rw[j, 1, 0] * x + Rw[j, 1, 1] * y + Rw[j, 1, 2] * z + tw[j, 1],
        Rw[j, 2, 0] * x + Rw[j, 2, 1] * y + Rw[j, 2, 2] * z + tw[j, 2],
    )


@compiled(inline="always")
def _place_row(sp, r, Rw, tw, out, i):  # pragma: no cover - compiled
    """out[i] = the world centre of sphere row r of `sp`."""
    out[i, 0], out[i, 1], out[i, 2] = _placed(sp, r, Rw, tw)


@compiled
def place(spheres, Rw, tw, out):  # pragma: no cover - compiled
    """World centres out (n, 3) of spheres (n, 5) fixed to joints (column JOINT)."""
    for s in range(spheres.shape[0]):
        _place_row(spheres, s, Rw, tw, out, s)


# -- distances ---------------------------------------------------------------------------


@compiled(inline="always")
def _grid_bound(lx, ly, lz, of, og, k):  # pragma: no cover - compiled
    """A lower bound on the distance from a point (obstacle frame) to grid obstacle k.

    The grid's cells are the voxels (side h); it holds, per cell, a lower bound D on the
    distance from its centre c to the occupied voxels' cubes (0 if occupied). A distance
    to a set changes no faster than the point moves: a point p in the cell is at least
    D - |p - c| from the cubes. Outside the grid's box (which holds every voxel), p is
    at least sqrt(g^2 + b^2) from the cubes, g its distance to the box and b the bound
    at its projection p' onto the box (the box is convex: |p - u|^2 >= |p - p'|^2 +
    |p' - u|^2 for every u in it).
    """
    ox, oy, oz = of[k, OF_GRID_CORNER], of[k, OF_GRID_CORNER + 1], of[k, OF_GRID_CORNER + 2]
    h = of[k, OF_GRID_CELL]
    nx, ny, nz = (
        int(of[k, OF_GRID_DIMS]),
        int(of[k, OF_GRID_DIMS + 1]),
        int(of[k, OF_GRID_DIMS + 2]),
    )
    base = int(of[k, OF_GRID_START])
    fx, fy, fz = (lx - ox) / h, (ly - oy) / h, (lz - oz) / h
    gx = max(-fx, 0.0, fx - nx) * h
    gy = max(-fy, 0.0, fy - ny) * h
    gz = max(-fz, 0.0, fz - nz) * h
    fx, fy, fz = min(max(fx, 0.0), nx), min(max(fy, 0.0), ny), min(max(fz, 0.0), nz)
    ix, iy, iz = min(int(fx), nx - 1), min(int(fy), ny - 1), min(int(fz), nz - 1)
    cx, cy, cz = (fx - ix - 0.5) * h, (fy - iy - 0.5) * h, (fz - iz - 0.5) * h
    b = og[base + (ix * ny + iy) * nz + iz] - np.sqrt(cx * cx + cy * cy + cz * cz)
    g2 = gx * gx + gy * gy + gz * gz
    if g2 > 0.0:
        b = max(b, 0.0)
        return np.sqrt(g2 + b * b)
    return b


@compiled(inline="always")
def point_obstacle(px, py, pz, of, ot, og, k):  # pragma: no cover - compiled
    """Signed distance from a point to solid obstacle k (negative inside).

    A BOUNDED obstacle is known only by its world box: near it the distance is unknown
    and reported as -inf, so the exact check decides. A GRID obstacle (occupied voxels
    with a distance grid in `og`) gives a lower bound, not the distance: collisions with
    it are proven by `proof_distance`.
    """
    t = OF_TRANSLATION
    dx, dy, dz = px - of[k, t], py - of[k, t + 1], pz - of[k, t + 2]
    kind = ot[k]
    if kind == BOUNDED:
        return -np.inf
    if kind == SPHERE:
        return np.sqrt(dx * dx + dy * dy + dz * dz) - of[k, OF_SIZE]
    R = OF_ROTATION  # into the obstacle frame: R^T d
    lx = of[k, R] * dx + of[k, R + 3] * dy + of[k, R + 6] * dz
    ly = of[k, R + 1] * dx + of[k, R + 4] * dy + of[k, R + 7] * dz
    lz = of[k, R + 2] * dx + of[k, R + 5] * dy + of[k, R + 8] * dz
    if kind == GRID:
        return _grid_bound(lx, ly, lz, of, og, k)
    if kind == BOX:
        qx = abs(lx) - of[k, OF_SIZE]
        qy = abs(ly) - of[k, OF_SIZE + 1]
        qz = abs(lz) - of[k, OF_SIZE + 2]
        ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
        return np.sqrt(ox * ox + oy * oy + oz * oz) + min(max(qx, max(qy, qz)), 0.0)
    qr = np.sqrt(lx * lx + ly * ly) - of[k, OF_SIZE]  # cylinder along z
    qa = abs(lz) - of[k, OF_SIZE + 1]
    orr, oa = max(qr, 0.0), max(qa, 0.0)
    return np.sqrt(orr * orr + oa * oa) + min(max(qr, qa), 0.0)


@compiled(inline="always")
def proof_distance(px, py, pz, of, ot, og, k):  # pragma: no cover - compiled
    """The distance from a point to obstacle k that an inner sphere must beat for a proof.

    `point_obstacle` for a solid. For a GRID, an upper bound on the distance to the
    cubes of its wide voxel sets (`hierarchy.proof_grid`): with D from the point's cell
    centre c to the nearest such voxel's centre, at most D + |p - c| (inf outside the
    grid or without a proof grid).
    """
    if ot[k] != GRID:
        return point_obstacle(px, py, pz, of, ot, og, k)
    start = of[k, OF_PROOF_START]
    if start < 0.0:
        return np.inf
    t, R = OF_TRANSLATION, OF_ROTATION
    dx, dy, dz = px - of[k, t], py - of[k, t + 1], pz - of[k, t + 2]
    lx = of[k, R] * dx + of[k, R + 3] * dy + of[k, R + 6] * dz
    ly = of[k, R + 1] * dx + of[k, R + 4] * dy + of[k, R + 7] * dz
    lz = of[k, R + 2] * dx + of[k, R + 5] * dy + of[k, R + 8] * dz
    h = of[k, OF_GRID_CELL]
    ny, nz = int(of[k, OF_GRID_DIMS + 1]), int(of[k, OF_GRID_DIMS + 2])
    fx = (lx - of[k, OF_GRID_CORNER]) / h
    fy = (ly - of[k, OF_GRID_CORNER + 1]) / h
    fz = (lz - of[k, OF_GRID_CORNER + 2]) / h
    if fx < 0.0 or fy < 0.0 or fz < 0.0 or fx >= of[k, OF_GRID_DIMS] or fy >= ny or fz >= nz:
        return np.inf
    ix, iy, iz = int(fx), int(fy), int(fz)
    cx, cy, cz = (fx - ix - 0.5) * h, (fy - iy - 0.5) * h, (fz - iz - 0.5) * h
    D = og[int(start) + (ix * ny + iy) * nz + iz]
    return D + np.sqrt(cx * cx + cy * cy + cz * cz)


@compiled(inline="always")
def _box_gap(px, py, pz, of, k):  # pragma: no cover - compiled
    """Distance from a point to obstacle k's world box (0 inside): a lower bound."""
    lo, hi = OF_BOX_LO, OF_BOX_HI
    gx = max(of[k, lo] - px, 0.0, px - of[k, hi])
    gy = max(of[k, lo + 1] - py, 0.0, py - of[k, hi + 1])
    gz = max(of[k, lo + 2] - pz, 0.0, pz - of[k, hi + 2])
    return np.sqrt(gx * gx + gy * gy + gz * gz)


@compiled(inline="always")
def _sphere_obstacle(cw, i, r, best, of, ot, og, k):  # pragma: no cover - compiled
    """A lower bound on the distance from the sphere at cw[i] (radius r) to obstacle k.

    The world box first (cheap); the obstacle's own shape only below `best`.
    """
    x, y, z = cw[i, 0], cw[i, 1], cw[i, 2]
    d = _box_gap(x, y, z, of, k) - r
    if d < best:
        d = point_obstacle(x, y, z, of, ot, og, k) - r
    return d


@compiled(inline="always")
def _sphere_sphere(cw, i, ri, j, rj):  # pragma: no cover - compiled
    """Distance between the spheres at cw[i] (radius ri) and cw[j] (radius rj)."""
    dx, dy, dz = cw[i, 0] - cw[j, 0], cw[i, 1] - cw[j, 1], cw[i, 2] - cw[j, 2]
    return np.sqrt(dx * dx + dy * dy + dz * dz) - ri - rj


# -- the sphere levels of one state --------------------------------------------------------


@compiled(inline="always")
def _groups_of(ix, geo):  # pragma: no cover - compiled
    """(first, end) group of geometry geo."""
    o = IX_RUNS + ix[IX_GROUPS] + 1
    return ix[o + geo], ix[o + geo + 1]


@compiled(inline="always")
def _spheres_of(ix, grp):  # pragma: no cover - compiled
    """(first, end) outer sphere of group grp."""
    return ix[IX_RUNS + grp], ix[IX_RUNS + grp + 1]


@compiled(inline="always")
def _inner_of(ix, geo):  # pragma: no cover - compiled
    """(first, end) inner sphere of geometry geo."""
    o = IX_RUNS + ix[IX_GROUPS] + ix[IX_GEOMETRIES] + 2
    return ix[o + geo], ix[o + geo + 1]


@compiled(inline="always")
def _place_groups(geo, sp, ix, Rw, tw, cw, done):  # pragma: no cover - compiled
    """Place geometry geo's group spheres (rows G.. of cw), once per state."""
    if done[geo]:
        return
    S, G = ix[IX_OUTER], ix[IX_GEOMETRIES]
    first, end = _groups_of(ix, geo)
    for grp in range(first, end):
        _place_row(sp, S + grp, Rw, tw, cw, G + grp)
    done[geo] = True


@compiled(inline="always")
def _place_spheres(grp, sp, ix, Rw, tw, cw, done):  # pragma: no cover - compiled
    """Place group grp's outer spheres (rows G + Gr.. of cw), once per state."""
    G, Gr = ix[IX_GEOMETRIES], ix[IX_GROUPS]
    if done[G + grp]:
        return
    first, end = _spheres_of(ix, grp)
    for s in range(first, end):
        _place_row(sp, s, Rw, tw, cw, G + Gr + s)
    done[G + grp] = True


@compiled(inline="always")
def _refine_obstacle(a, b, best, stop, sp, ix, of, ot, og, Rw, tw, cw, done):  # pragma: no cover
    """The least outer-sphere distance of geometry a to obstacle b, if below `best`.

    Groups first: a group farther than `best` skips its spheres. With `stop`, the first
    overlap ends the search (only the verdict is wanted).
    """
    S, G, Gr = ix[IX_OUTER], ix[IX_GEOMETRIES], ix[IX_GROUPS]
    first, end = _groups_of(ix, a)
    for g in range(first, end):
        if _sphere_obstacle(cw, G + g, sp[S + g, RADIUS], best, of, ot, og, b) >= best:
            continue
        _place_spheres(g, sp, ix, Rw, tw, cw, done)
        s0, s1 = _spheres_of(ix, g)
        for s in range(s0, s1):
            ds = _sphere_obstacle(cw, G + Gr + s, sp[s, RADIUS], best, of, ot, og, b)
            if ds < best:
                best = ds
                if stop and best <= 0.0:
                    return best
    return best


@compiled(inline="always")
def _refine_self(a, b, best, stop, sp, ix, Rw, tw, cw, done):  # pragma: no cover - compiled
    """The least outer-sphere distance of robot geometries a and b, if below `best`."""
    S, G, Gr = ix[IX_OUTER], ix[IX_GEOMETRIES], ix[IX_GROUPS]
    ga0, ga1 = _groups_of(ix, a)
    gb0, gb1 = _groups_of(ix, b)
    for g in range(ga0, ga1):
        gr = sp[S + g, RADIUS]
        for h in range(gb0, gb1):
            hr = sp[S + h, RADIUS]
            if _sphere_sphere(cw, G + g, gr, G + h, hr) >= best:
                continue
            _place_spheres(g, sp, ix, Rw, tw, cw, done)
            _place_spheres(h, sp, ix, Rw, tw, cw, done)
            s0, s1 = _spheres_of(ix, g)
            u0, u1 = _spheres_of(ix, h)
            for s in range(s0, s1):
                sr = sp[s, RADIUS]
                if _sphere_sphere(cw, G + Gr + s, sr, G + h, hr) >= best:
                    continue
                for u in range(u0, u1):
                    du = _sphere_sphere(cw, G + Gr + s, sr, G + Gr + u, sp[u, RADIUS])
                    if du < best:
                        best = du
        if stop and best <= 0.0:
            return best
    return best


@compiled(inline="always")
def _inner_proof(a, b, sp, ix, of, ot, og, Rw, tw):  # pragma: no cover - compiled
    """True if an inner sphere of geometry a overlaps obstacle b: a proven collision."""
    S, Gr, G = ix[IX_OUTER], ix[IX_GROUPS], ix[IX_GEOMETRIES]
    first, end = _inner_of(ix, a)
    for s in range(first, end):
        r = S + Gr + G + s
        x, y, z = _placed(sp, r, Rw, tw)
        if proof_distance(x, y, z, of, ot, og, b) < sp[r, RADIUS]:
            return True
    return False


@compiled
def _state(q, need, cap, stop, jf, ji, sp, ix, of, ot, og, pr, wf, wb, out):  # pragma: no cover
    """Bounds out (P,) at q, and the verdict: FREE, UNDECIDED, or COLLIDES.

    A pair is refined to its spheres below min(need[p], cap) (and always below PROVEN,
    to tell apart from overlapping); beyond that it keeps its coarser bound. A negative
    need[p] skips the pair: the caller has proven it apart and set out[p] itself. With
    `stop` the first overlap ends the refinement of the other pairs (only a proof of
    collision is still looked for): the verdict is then right, the bounds are not.
    """
    J = jf.shape[0]
    S, Gr, G = ix[IX_OUTER], ix[IX_GROUPS], ix[IX_GEOMETRIES]
    Rw = wf[0 : 9 * J].reshape((J, 3, 3))
    tw = wf[9 * J : 12 * J].reshape((J, 3))
    cw = wf[12 * J : 12 * J + 3 * (G + Gr + S)].reshape((G + Gr + S, 3))
    forward_kinematics(q, jf, ji, Rw, tw)
    for g in range(G):  # bounding spheres: rows 0..G-1 of cw
        _place_row(sp, S + Gr + g, Rw, tw, cw, g)
    wb[:] = False
    verdict = FREE
    for p in range(pr.shape[0]):
        if need[p] < 0.0:
            continue  # the caller already knows this pair apart (out[p] is set)
        a, b, obstacle = pr[p, PR_A], pr[p, PR_B], pr[p, PR_OBSTACLE]
        settled = stop and verdict == UNDECIDED  # only a proof of collision still matters
        threshold = PROVEN if settled else max(min(need[p], cap), PROVEN)
        ar = sp[S + Gr + a, RADIUS]
        if obstacle:  # written out: a helper with array arguments costs here, once per pair
            x, y, z = cw[a, 0], cw[a, 1], cw[a, 2]
            d = _box_gap(x, y, z, of, b) - ar
            if d < threshold:
                d = point_obstacle(x, y, z, of, ot, og, b) - ar
        else:
            d = _sphere_sphere(cw, a, ar, b, sp[S + Gr + b, RADIUS])
        if d >= threshold:
            out[p] = d
            continue
        if not settled:
            _place_groups(a, sp, ix, Rw, tw, cw, wb)
            if obstacle:
                best = _refine_obstacle(a, b, threshold, stop, sp, ix, of, ot, og, Rw, tw, cw, wb)
            else:
                _place_groups(b, sp, ix, Rw, tw, cw, wb)
                best = _refine_self(a, b, threshold, stop, sp, ix, Rw, tw, cw, wb)
            d = max(best, d)
            if d > 0.0:
                out[p] = d
                continue
        out[p] = d  # the outer spheres overlap (or the verdict is open already)
        if pr[p, PR_PROOF] and _inner_proof(a, b, sp, ix, of, ot, og, Rw, tw):
            return COLLIDES
        verdict = UNDECIDED
    return verdict


# -- decisions -----------------------------------------------------------------------------


@compiled
def open_pairs(bound, out):  # pragma: no cover - compiled
    """out[p] > 0 for the pairs an undecided state's bounds (`_state`) leave open, else 0.

    A pair is open unless its bound proves it apart; with a stopped refinement (`_state`
    with `stop`) some open pairs may be apart: the set is a superset, never missing one.
    An open pair's value is how far its spheres overlap (PROVEN - bound): the exact check
    asks the deepest first, the likeliest to collide.
    """
    for p in range(bound.shape[0]):
        out[p] = PROVEN - bound[p] if bound[p] < PROVEN else 0.0


@compiled
def decide_many(Q, need, jf, ji, sp, ix, of, ot, og, pr, wf, wb, bound, out):  # pragma: no cover
    """Verdicts out (N,) of the states Q (N, dof); stops after the first COLLIDES.

    Returns the number of states decided. `need` (P,) is all zeros and `bound` (P,)
    scratch: only the verdicts are wanted.
    """
    for n in range(Q.shape[0]):
        out[n] = _state(Q[n], need, 0.0, True, jf, ji, sp, ix, of, ot, og, pr, wf, wb, bound)
        if out[n] == COLLIDES:
            return n + 1
    return Q.shape[0]


@compiled
def decide_motion(  # pragma: no cover - compiled
    qa, d, ts, need, jf, ji, sp, ix, of, ot, og, pr, wf, wb, bound, undecided, opened
):
    """Verdicts on the states qa + t d for t in ts (in that order); stops at a collision.

    Returns (n, m): n the number of states decided (the last one COLLIDES if n is short
    of len(ts), or if it is and that state was proven colliding: see the sign of m),
    m the number of undecided states, whose indices into ts are undecided[:m]; m is -1
    when a state was proven colliding. Row i of `opened` (rows >= len(ts), one column per
    pair of `pr`) marks with a positive value the pairs the spheres left open at the i-th
    undecided state: only those can collide there (`open_pairs`).
    """
    q = np.empty(qa.shape[0])
    m = 0
    for n in range(ts.shape[0]):
        for i in range(qa.shape[0]):
            q[i] = qa[i] + ts[n] * d[i]
        v = _state(q, need, 0.0, True, jf, ji, sp, ix, of, ot, og, pr, wf, wb, bound)
        if v == COLLIDES:
            return n + 1, -1
        if v == UNDECIDED:
            undecided[m] = n
            open_pairs(bound, opened[m])
            m += 1
    return ts.shape[0], m


@compiled
def bounds(q, need, cap, jf, ji, sp, ix, of, ot, og, pr, wf, wb, out):  # pragma: no cover
    """Lower bounds out (P,) of every pair's distance at q, refined below min(need, cap)."""
    return _state(q, need, cap, False, jf, ji, sp, ix, of, ot, og, pr, wf, wb, out)


# -- certification -------------------------------------------------------------------------


@compiled
def _grow_rows(a, n):  # pragma: no cover - compiled
    """A copy of the rows of `a` in an array of n rows (the rest uninitialised).

    Copied element by element: a slice assignment makes numba compile its broadcast
    checks and their error messages, seconds of the first compile.
    """
    out = np.empty((n, a.shape[1]), dtype=a.dtype)
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            out[i, j] = a[i, j]
    return out


@compiled
def _grow(a, n):  # pragma: no cover - compiled
    """A copy of `a` in an array of n entries (the rest uninitialised)."""
    out = np.empty(n, dtype=a.dtype)
    for i in range(a.shape[0]):
        out[i] = a[i]
    return out


@compiled(inline="always")
def _open(need, c):  # pragma: no cover - compiled
    """A pair not proven apart (need < 0: inherited, proven)."""
    return need >= 0.0 and c < PROVEN


@compiled(inline="always")
def _asked(need, c):  # pragma: no cover - compiled
    """A pair the midpoint asks of the exact level: short of its need, or left open."""
    return (need > 0.0 and c < need) or _open(need, c)


@compiled(inline="always")
def _exact_short(need, c, exact_margin):  # pragma: no cover - compiled
    """A pair short of a need it asks of the exact geometry.

    A need up to `exact_margin`, or any need of a pair whose hulls touch (c < PROVEN
    after the hull distance): no split gains a hull bound there, and without the exact
    distance the halves would split down to the tolerance.
    """
    return need > 0.0 and c < need and (need <= exact_margin or c < PROVEN)


@compiled
def open_valid(q, need, c, marks, token):  # pragma: no cover - compiled
    """The exact check of the pairs the bounds c leave open at q (need < 0: proven apart).

    Deepest sphere overlap first (`open_pairs`); True if none of them collides.
    """
    any_open = False
    for k in range(c.shape[0]):
        marks[k] = PROVEN - c[k] if _open(need[k], c[k]) else 0.0
        any_open = any_open or marks[k] > 0.0
    if not any_open:
        return True
    return callback.call(token, callback.OPEN_VALID, q, marks) == 1


@compiled
def finish(qm, need, c, asked, token, exact_margin):  # pragma: no cover - compiled
    """Give state qm the clearances `need` the sphere bounds c lack, from the exact level.

    The pairs short of their need or left open by the spheres are asked their hull
    distances (the call back's marks carry the clearance wanted, at least 2 PROVEN);
    those the hulls leave touching get the exact check (COLLIDES if it fails); those
    still short of a need up to `exact_margin` are asked their exact distances. c is
    raised to every bound gained: a distance that falls short of the
    need still helps the halves, where a yes/no margin query would give nothing. The
    state's verdict is decided: every pair is proven apart or checked exactly.
    """
    P = need.shape[0]
    ask = False
    for k in range(P):
        asked[k] = max(need[k], 2.0 * PROVEN) if _asked(need[k], c[k]) else 0.0
        ask = ask or asked[k] > 0.0
    if not ask:
        return FREE
    callback.call(token, callback.DISTANCES, qm, asked)
    for k in range(P):
        if _asked(need[k], c[k]):
            c[k] = max(c[k], asked[k])
    if not open_valid(qm, need, c, asked, token):
        return COLLIDES
    short = False
    for k in range(P):
        asked[k] = need[k] if _exact_short(need[k], c[k], exact_margin) else 0.0
        short = short or asked[k] > 0.0
    if short:
        callback.call(token, callback.EXACT_DISTANCES, qm, asked)
        for k in range(P):
            if _exact_short(need[k], c[k], exact_margin):
                c[k] = max(c[k], asked[k])
    return FREE


@compiled
def certify_motion(  # noqa: C901
    qa,
    d,
    Wm,
    tol,
    handoff,
    cap,
    jf,
    ji,
    sp,
    ix,
    of,
    ot,
    og,
    pr,
    wf,
    wb,
    token,
    exact_margin,
    max_states,
    left,
):  # pragma: no cover - compiled
    """The motion qa -> qa + d by conservative advancement (`planner.collision.certificate`).

    The rule of `certificate.advance`, compiled, with the sphere bounds as the cheap level
    and the exact level called back through `token` (`callback`). Intervals are split in
    breadth-first order. An interval whose endpoints' bounds c_a + c_b exceed how far its
    pairs can approach (Wm @ |dq|) is certified free; one whose motion bound is at most
    `tol` is accepted (its ends are checked states). The midpoint of an interval whose
    bound is at most `handoff` asks the exact level for the clearances the spheres lack
    (`finish`); any other state the spheres leave undecided gets the exact check of the
    pairs they left open at that state. qa is assumed valid; its bounds are computed.

    Budgets, for callers that would rather give up than pay (simplification): before an
    interval is split, the certificate stops, UNDECIDED (not certified), once it has
    bounded `max_states` states or `left[0]` (the exact queries the caller's exact level
    still allows; read, never written here) is spent. Without budgets (the largest
    integers) it runs to its verdict.

    Returns (status, t, T, C): status COLLIDES, FREE or UNDECIDED; t the fraction of the
    state found in collision (-1 otherwise); T (rows,) the fraction of each bounded state,
    in the order bounded (qa, qa + d, then the midpoints); C (rows, P) their clearances (>= 0).
    """
    P = pr.shape[0]
    n = qa.shape[0]
    bfull = np.zeros(P)
    for k in range(P):
        for i in range(n):
            bfull[k] += Wm[k, i] * abs(d[i])
    C = np.empty((32, P))
    T = np.empty(32)
    marks = np.empty(P)
    qm = np.empty(n)
    T[0], T[1] = 0.0, 1.0
    _state(qa, bfull, cap, False, jf, ji, sp, ix, of, ot, og, pr, wf, wb, C[0])
    np.maximum(C[0], 0.0, C[0])
    for i in range(n):
        qm[i] = qa[i] + d[i]
    v = _state(qm, bfull, cap, False, jf, ji, sp, ix, of, ot, og, pr, wf, wb, C[1])
    if v == COLLIDES or (v == UNDECIDED and not open_valid(qm, bfull, C[1], marks, token)):
        return COLLIDES, 1.0, T[:2], C[:2]
    np.maximum(C[1], 0.0, C[1])
    nrows = 2
    it = np.empty((16, 2))  # queue of intervals: (ta, tb)
    ir = np.empty((16, 2), dtype=np.int64)  # and the rows of their ends' clearances
    it[0, 0], it[0, 1], ir[0, 0], ir[0, 1] = 0.0, 1.0, 0, 1
    head, tail = 0, 1
    need = np.empty(P)
    while head < tail:
        ta, tb, ra, rb = it[head, 0], it[head, 1], ir[head, 0], ir[head, 1]
        head += 1
        span = tb - ta
        bmax = 0.0
        certified = True
        for k in range(P):
            bk = bfull[k] * span
            bmax = max(bmax, bk)
            if C[ra, k] + C[rb, k] < bk:
                certified = False
        if certified or bmax <= tol:
            continue
        if nrows >= max_states or left[0] <= 0:
            return UNDECIDED, -1.0, T[:nrows], C[:nrows]
        tm = 0.5 * (ta + tb)
        for i in range(n):
            qm[i] = qa[i] + tm * d[i]
        if nrows == C.shape[0]:
            C = _grow_rows(C, 2 * nrows)
            T = _grow(T, 2 * nrows)
        rm = nrows
        nrows += 1
        T[rm] = tm
        for k in range(P):
            half = 0.5 * bfull[k] * span
            lo, hi = min(C[ra, k], C[rb, k]), max(C[ra, k], C[rb, k])
            if lo + hi >= 2.0 * half and hi - half > PROVEN:
                # certified on this interval already: the midpoint inherits hi - half, which
                # certifies both halves for this pair (hi - half >= half - lo), uncomputed
                C[rm, k] = hi - half
                need[k] = -1.0
            else:
                need[k] = max(half - lo, 0.0)
        v = _state(qm, need, cap, False, jf, ji, sp, ix, of, ot, og, pr, wf, wb, C[rm])
        if v == COLLIDES:
            return COLLIDES, tm, T[:nrows], C[:nrows]
        if bmax <= handoff:
            if finish(qm, need, C[rm], marks, token, exact_margin) == COLLIDES:
                return COLLIDES, tm, T[:nrows], C[:nrows]
        elif v == UNDECIDED and not open_valid(qm, need, C[rm], marks, token):
            return COLLIDES, tm, T[:nrows], C[:nrows]
        np.maximum(C[rm], 0.0, C[rm])
        if tail + 2 > it.shape[0]:
            it = _grow_rows(it, 2 * it.shape[0])
            ir = _grow_rows(ir, 2 * ir.shape[0])
        it[tail, 0], it[tail, 1], ir[tail, 0], ir[tail, 1] = ta, tm, ra, rm
        it[tail + 1, 0], it[tail + 1, 1], ir[tail + 1, 0], ir[tail + 1, 1] = tm, tb, rm, rb
        tail += 2
    return FREE, -1.0, T[:nrows], C[:nrows]


__all__ = [
    "BOUNDED",
    "BOX",
    "COLLIDES",
    "CYLINDER",
    "FREE",
    "GRID",
    "OF_COLUMNS",
    "PRISMATIC",
    "PROVEN",
    "REVOLUTE",
    "ROOT",
    "SPHERE",
    "UNDECIDED",
    "NO_STATE_BUDGET",
    "bounds",
    "certify_motion",
    "no_exact_budget",
    "decide_many",
    "decide_motion",
    "finish",
    "forward_kinematics",
    "open_pairs",
    "open_valid",
    "place",
    "point_obstacle",
    "proof_distance",
    "scratch_sizes",
]
