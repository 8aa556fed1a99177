"""Compiled kernels of the sphere hierarchy: forward kinematics, sphere distances, decisions.

numba-compiled and cached on disk (a machine compiles them once; `HierarchicalChecker`
loads them before any timed call). The arrays, packed by `planner.collision.hierarchy`:

- joints `jf` (J, 15) float: placement rotation (9, row-major), translation (3), axis (3);
  `ji` (J, 3) int: parent joint, type (0 root, 1 revolute, 2 prismatic), index in q;
- spheres `sp` (S + Gr + G + I, 5): centre in its joint's frame (3), radius, joint; first
  the S outer spheres sorted by group, then the Gr groups' enclosing spheres, the G
  geometries' bounding spheres, the I inner spheres. `ix` int: S, Gr, G, I, then the
  sphere starts per group (Gr + 1), the group starts per geometry (G + 1), the inner
  sphere starts per geometry (G + 1);
- obstacles `of` (K, 29): rotation (9), translation (3), size (3: box half extents,
  sphere (r, 0, 0), cylinder (r, half length, 0)), world box lo (3), hi (3), and for a
  distance grid its lower corner in the obstacle frame (3), cell side, cells per axis
  (3), start in `og`; `ot` (K,) kind 0 box, 1 sphere, 2 cylinder, 3 bounded (only its
  world box is known), 4 grid (occupied voxels: `og` float32 holds every grid's
  distances, flattened x-major);
- pairs `pr` (P, 4) int: geometry a, b (a geometry, or an obstacle), 1 if b is an
  obstacle, 1 if an inner sphere of a overlapping b proves a collision;
- scratch `wf` float and `wb` bool, sized by `scratch_sizes`: frames and centres placed
  on demand (a kernel call allocates nothing).

Distances are signed: negative where spheres overlap. A pair's bound is a lower bound on
the distance of its geometries, because the outer spheres contain them. Helpers take
scalars, not arrays, in the hot loops: a call with array arguments costs more than the
arithmetic it would save.
"""

from __future__ import annotations

import numba
import numpy as np

from planner.collision import callback

BOX, SPHERE, CYLINDER, BOUNDED, GRID = 0, 1, 2, 3, 4
GRID_COLUMNS = 29  # columns of `of` (a distance grid's description needs the last 8)
HALF_DIAGONAL = 0.5 * np.sqrt(3.0)  # of a unit cube
ROOT, REVOLUTE, PRISMATIC = 0, 1, 2
FREE, UNDECIDED, COLLIDES = 1, 0, -1
PROVEN = 1e-12  # [m] a bound above this proves a pair apart


def scratch_sizes(J: int, S: int, Gr: int, G: int) -> tuple[int, int]:
    """Sizes of the float and bool scratch arrays for J joints and S, Gr, G spheres."""
    return J * 12 + 3 * (G + Gr + S), G + Gr


@numba.njit(cache=True, inline="always")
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


@numba.njit(cache=True)
def forward_kinematics(q, jf, ji, Rw, tw):  # pragma: no cover - compiled
    """World rotation Rw (J, 3, 3) and translation tw (J, 3) of every joint frame at q."""
    J = jf.shape[0]
    Rm = np.empty((3, 3))
    M = np.empty((3, 3))
    for j in range(J):
        parent, kind, iq = ji[j, 0], ji[j, 1], ji[j, 2]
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
                acc += Rw[parent, a, b] * P[9 + b]
            tw[j, a] = acc
            for b in range(3):
                acc = 0.0
                for k in range(3):
                    acc += Rw[parent, a, k] * P[3 * k + b]
                Rm[a, b] = acc
        ax, ay, az = P[12], P[13], P[14]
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


@numba.njit(cache=True)
def place(spheres, Rw, tw, out):  # pragma: no cover - compiled
    """World centres out (n, 3) of spheres (n, 5) fixed to joints (column 4)."""
    for s in range(spheres.shape[0]):
        j = int(spheres[s, 4])
        x, y, z = spheres[s, 0], spheres[s, 1], spheres[s, 2]
        for a in range(3):
            out[s, a] = Rw[j, a, 0] * x + Rw[j, a, 1] * y + Rw[j, a, 2] * z + tw[j, a]


@numba.njit(cache=True, inline="always")
def _grid_bound(lx, ly, lz, of, og, k):  # pragma: no cover - compiled
    """A lower bound on the distance from a point (obstacle frame) to grid obstacle k.

    The grid's cells are the voxels (side h); it holds, per cell, the distance D from
    its centre c to the nearest occupied voxel's centre (0 if occupied). A point p in
    the cell is at least D - |p - c| from that centre, and a voxel reaches at most its
    half diagonal from its centre. Outside the grid, the distance to the grid's box
    (which holds every voxel).
    """
    ox, oy, oz, h = of[k, 21], of[k, 22], of[k, 23], of[k, 24]  # grid's lower corner, cell
    nx, ny, nz, base = int(of[k, 25]), int(of[k, 26]), int(of[k, 27]), int(of[k, 28])
    fx, fy, fz = (lx - ox) / h, (ly - oy) / h, (lz - oz) / h
    if fx < 0.0 or fy < 0.0 or fz < 0.0 or fx >= nx or fy >= ny or fz >= nz:
        gx = max(-fx, 0.0, fx - nx) * h
        gy = max(-fy, 0.0, fy - ny) * h
        gz = max(-fz, 0.0, fz - nz) * h
        return np.sqrt(gx * gx + gy * gy + gz * gz)
    ix, iy, iz = int(fx), int(fy), int(fz)
    cx, cy, cz = (fx - ix - 0.5) * h, (fy - iy - 0.5) * h, (fz - iz - 0.5) * h
    D = og[base + (ix * ny + iy) * nz + iz]
    return D - np.sqrt(cx * cx + cy * cy + cz * cz) - HALF_DIAGONAL * h


@numba.njit(cache=True, inline="always")
def point_obstacle(px, py, pz, of, ot, og, k):  # pragma: no cover - compiled
    """Signed distance from a point to solid obstacle k (negative inside).

    A BOUNDED obstacle is known only by its world box: near it the distance is unknown
    and reported as -inf, so the exact check decides. A GRID obstacle (occupied voxels
    with a distance grid in `og`) gives a lower bound, not the distance: it is never
    solid, so no collision is proven from it.
    """
    dx, dy, dz = px - of[k, 9], py - of[k, 10], pz - of[k, 11]
    kind = ot[k]
    if kind == BOUNDED:
        return -np.inf
    if kind == SPHERE:
        return np.sqrt(dx * dx + dy * dy + dz * dz) - of[k, 12]
    lx = of[k, 0] * dx + of[k, 3] * dy + of[k, 6] * dz  # into the obstacle frame: R^T d
    ly = of[k, 1] * dx + of[k, 4] * dy + of[k, 7] * dz
    lz = of[k, 2] * dx + of[k, 5] * dy + of[k, 8] * dz
    if kind == GRID:
        return _grid_bound(lx, ly, lz, of, og, k)
    if kind == BOX:
        qx = abs(lx) - of[k, 12]
        qy = abs(ly) - of[k, 13]
        qz = abs(lz) - of[k, 14]
        ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
        return np.sqrt(ox * ox + oy * oy + oz * oz) + min(max(qx, max(qy, qz)), 0.0)
    qr = np.sqrt(lx * lx + ly * ly) - of[k, 12]  # cylinder along z
    qa = abs(lz) - of[k, 13]
    orr, oa = max(qr, 0.0), max(qa, 0.0)
    return np.sqrt(orr * orr + oa * oa) + min(max(qr, qa), 0.0)


@numba.njit(cache=True, inline="always")
def _box_gap(px, py, pz, of, k):  # pragma: no cover - compiled
    """Distance from a point to obstacle k's world box (0 inside): a lower bound."""
    gx = max(of[k, 15] - px, 0.0, px - of[k, 18])
    gy = max(of[k, 16] - py, 0.0, py - of[k, 19])
    gz = max(of[k, 17] - pz, 0.0, pz - of[k, 20])
    return np.sqrt(gx * gx + gy * gy + gz * gz)


@numba.njit(cache=True)
def _state(q, need, cap, stop, jf, ji, sp, ix, of, ot, og, pr, wf, wb, out):  # noqa: C901
    """Bounds out (P,) at q, and the verdict: FREE, UNDECIDED, or COLLIDES.

    A pair is refined to its spheres below min(need[p], cap) (and always below PROVEN,
    to tell apart from overlapping); beyond that it keeps its coarser bound. A negative
    need[p] skips the pair: the caller has proven it apart and set out[p] itself. With `stop`
    the first overlap ends the refinement of the other pairs (only a proof of collision
    is still looked for): the verdict is then right, the bounds are not.

    Written out in one loop on purpose: in numba a helper called per pair or per sphere
    costs more than the arithmetic (the refinement is inlined by hand).
    """
    J = jf.shape[0]
    S, Gr, G = ix[0], ix[1], ix[2]
    go0, gb0, si0 = S, S + Gr, S + Gr + G  # rows of groups, bounds, inner spheres in sp
    gsph0, gg0, gi0 = 4, 5 + Gr, 6 + Gr + G  # starts of the index runs in ix
    Rw = wf[0 : 9 * J].reshape((J, 3, 3))
    tw = wf[9 * J : 12 * J].reshape((J, 3))
    cw = wf[12 * J : 12 * J + 3 * (G + Gr + S)].reshape((G + Gr + S, 3))  # world centres
    done = wb  # G geometries' groups placed, then Gr groups' spheres placed
    forward_kinematics(q, jf, ji, Rw, tw)
    for g in range(G):  # bounding spheres: rows 0..G-1 of cw
        r = gb0 + g
        j = int(sp[r, 4])
        x, y, z = sp[r, 0], sp[r, 1], sp[r, 2]
        for c in range(3):
            cw[g, c] = Rw[j, c, 0] * x + Rw[j, c, 1] * y + Rw[j, c, 2] * z + tw[j, c]
    done[:] = False
    verdict = FREE
    for p in range(pr.shape[0]):
        if need[p] < 0.0:
            continue  # the caller already knows this pair apart (out[p] is set)
        a, b = pr[p, 0], pr[p, 1]
        threshold = max(min(need[p], cap), PROVEN)
        if stop and verdict == UNDECIDED:
            threshold = PROVEN
        ax_, ay_, az_, ar = cw[a, 0], cw[a, 1], cw[a, 2], sp[gb0 + a, 3]
        if pr[p, 2]:
            gx = max(of[b, 15] - ax_, 0.0, ax_ - of[b, 18])
            gy = max(of[b, 16] - ay_, 0.0, ay_ - of[b, 19])
            gz = max(of[b, 17] - az_, 0.0, az_ - of[b, 20])
            d = np.sqrt(gx * gx + gy * gy + gz * gz) - ar
            if d < threshold:
                d = point_obstacle(ax_, ay_, az_, of, ot, og, b) - ar
        else:
            dx, dy, dz = ax_ - cw[b, 0], ay_ - cw[b, 1], az_ - cw[b, 2]
            d = np.sqrt(dx * dx + dy * dy + dz * dz) - ar - sp[gb0 + b, 3]
        if d >= threshold:
            out[p] = d
            continue
        if stop and verdict == UNDECIDED and not pr[p, 3]:
            out[p] = d  # open already, and no proof possible here
            continue
        if not (stop and verdict == UNDECIDED):
            # refine over the spheres, groups first; centres placed on demand
            best = threshold
            for x_ in range(2):
                geo = a if x_ == 0 else b
                if x_ == 1 and pr[p, 2]:
                    break
                if not done[geo]:
                    for grp in range(ix[gg0 + geo], ix[gg0 + geo + 1]):
                        r = go0 + grp
                        j = int(sp[r, 4])
                        x, y, z = sp[r, 0], sp[r, 1], sp[r, 2]
                        for c in range(3):
                            cw[G + grp, c] = (
                                Rw[j, c, 0] * x + Rw[j, c, 1] * y + Rw[j, c, 2] * z + tw[j, c]
                            )
                    done[geo] = True
            for g in range(ix[gg0 + a], ix[gg0 + a + 1]):
                gx_, gy_, gz_, gr = cw[G + g, 0], cw[G + g, 1], cw[G + g, 2], sp[go0 + g, 3]
                if pr[p, 2]:
                    ex = max(of[b, 15] - gx_, 0.0, gx_ - of[b, 18])
                    ey = max(of[b, 16] - gy_, 0.0, gy_ - of[b, 19])
                    ez = max(of[b, 17] - gz_, 0.0, gz_ - of[b, 20])
                    dg = np.sqrt(ex * ex + ey * ey + ez * ez) - gr
                    if dg < best:
                        dg = point_obstacle(gx_, gy_, gz_, of, ot, og, b) - gr
                    if dg >= best:
                        continue
                    if not done[G + g]:
                        for s in range(ix[gsph0 + g], ix[gsph0 + g + 1]):
                            j = int(sp[s, 4])
                            x, y, z = sp[s, 0], sp[s, 1], sp[s, 2]
                            for c in range(3):
                                cw[G + Gr + s, c] = (
                                    Rw[j, c, 0] * x + Rw[j, c, 1] * y + Rw[j, c, 2] * z + tw[j, c]
                                )
                        done[G + g] = True
                    for s in range(ix[gsph0 + g], ix[gsph0 + g + 1]):
                        sx, sy, sz, sr = (
                            cw[G + Gr + s, 0],
                            cw[G + Gr + s, 1],
                            cw[G + Gr + s, 2],
                            sp[s, 3],
                        )
                        ex = max(of[b, 15] - sx, 0.0, sx - of[b, 18])
                        ey = max(of[b, 16] - sy, 0.0, sy - of[b, 19])
                        ez = max(of[b, 17] - sz, 0.0, sz - of[b, 20])
                        ds = np.sqrt(ex * ex + ey * ey + ez * ez) - sr
                        if ds < best:
                            ds = point_obstacle(sx, sy, sz, of, ot, og, b) - sr
                            if ds < best:
                                best = ds
                                if stop and best <= 0.0:
                                    break
                else:
                    for h in range(ix[gg0 + b], ix[gg0 + b + 1]):
                        hx, hy, hz, hr = cw[G + h, 0], cw[G + h, 1], cw[G + h, 2], sp[go0 + h, 3]
                        dx, dy, dz = gx_ - hx, gy_ - hy, gz_ - hz
                        if np.sqrt(dx * dx + dy * dy + dz * dz) - gr - hr >= best:
                            continue
                        for grp in (g, h):
                            if not done[G + grp]:
                                for s in range(ix[gsph0 + grp], ix[gsph0 + grp + 1]):
                                    j = int(sp[s, 4])
                                    x, y, z = sp[s, 0], sp[s, 1], sp[s, 2]
                                    for c in range(3):
                                        cw[G + Gr + s, c] = (
                                            Rw[j, c, 0] * x
                                            + Rw[j, c, 1] * y
                                            + Rw[j, c, 2] * z
                                            + tw[j, c]
                                        )
                                done[G + grp] = True
                        for s in range(ix[gsph0 + g], ix[gsph0 + g + 1]):
                            sx, sy, sz = cw[G + Gr + s, 0], cw[G + Gr + s, 1], cw[G + Gr + s, 2]
                            sr = sp[s, 3]
                            dx, dy, dz = sx - hx, sy - hy, sz - hz
                            if np.sqrt(dx * dx + dy * dy + dz * dz) - sr - hr >= best:
                                continue
                            for u in range(ix[gsph0 + h], ix[gsph0 + h + 1]):
                                ux = cw[G + Gr + u, 0]
                                uy = cw[G + Gr + u, 1]
                                uz = cw[G + Gr + u, 2]
                                dx, dy, dz = sx - ux, sy - uy, sz - uz
                                du = np.sqrt(dx * dx + dy * dy + dz * dz) - sr - sp[u, 3]
                                if du < best:
                                    best = du
                if stop and best <= 0.0:
                    break
            d = max(best, d)
            if d > 0.0:
                out[p] = d
                continue
        # the outer spheres overlap (or the verdict is open): is there a proof of contact?
        out[p] = d
        if pr[p, 3]:
            for s in range(ix[gi0 + a], ix[gi0 + a + 1]):
                r = si0 + s
                j = int(sp[r, 4])
                x, y, z = sp[r, 0], sp[r, 1], sp[r, 2]
                px = Rw[j, 0, 0] * x + Rw[j, 0, 1] * y + Rw[j, 0, 2] * z + tw[j, 0]
                py = Rw[j, 1, 0] * x + Rw[j, 1, 1] * y + Rw[j, 1, 2] * z + tw[j, 1]
                pz = Rw[j, 2, 0] * x + Rw[j, 2, 1] * y + Rw[j, 2, 2] * z + tw[j, 2]
                if point_obstacle(px, py, pz, of, ot, og, b) < sp[r, 3]:
                    return COLLIDES
        verdict = UNDECIDED
    return verdict


@numba.njit(cache=True)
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


@numba.njit(cache=True)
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


@numba.njit(cache=True)
def open_pairs(bound, out):  # pragma: no cover - compiled
    """out[p] > 0 for the pairs an undecided state's bounds (`_state`) leave open, else 0.

    A pair is open unless its bound proves it apart; with a stopped refinement (`_state`
    with `stop`) some open pairs may be apart: the set is a superset, never missing one.
    An open pair's value is how far its spheres overlap (PROVEN - bound): the exact check
    asks the deepest first, the likeliest to collide.
    """
    for p in range(bound.shape[0]):
        out[p] = PROVEN - bound[p] if bound[p] < PROVEN else 0.0


@numba.njit(cache=True)
def bounds(q, need, cap, jf, ji, sp, ix, of, ot, og, pr, wf, wb, out):  # pragma: no cover
    """Lower bounds out (P,) of every pair's distance at q, refined below min(need, cap)."""
    return _state(q, need, cap, False, jf, ji, sp, ix, of, ot, og, pr, wf, wb, out)


@numba.njit(cache=True)
def _grow_rows(a, n):  # pragma: no cover - compiled
    out = np.empty((n, a.shape[1]))
    out[: a.shape[0]] = a
    return out


@numba.njit(cache=True)
def _grow(a, n):  # pragma: no cover - compiled
    out = np.empty(n, dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


@numba.njit(cache=True, inline="always")
def _open(need, c):  # pragma: no cover - compiled
    """A pair not proven apart at the midpoint (need < 0: inherited, proven)."""
    return need >= 0.0 and c < PROVEN


@numba.njit(cache=True, inline="always")
def _asked(need, c):  # pragma: no cover - compiled
    """A pair the midpoint asks of the exact level: short of its need, or left open."""
    return (need > 0.0 and c < need) or _open(need, c)


@numba.njit(cache=True, inline="always")
def _exact_short(need, c, exact_margin):  # pragma: no cover - compiled
    """A pair still short of a need small enough to ask of the exact geometry."""
    return need > 0.0 and c < need and need <= exact_margin


@numba.njit(cache=True)
def _finish(qm, need, c, asked, token, exact_margin):  # pragma: no cover - compiled
    """Give midpoint qm the clearances `need` the sphere bounds c lack, from the exact level.

    The pairs short of their need or left open by the spheres are asked their hull
    distances; those the hulls leave touching get the exact check (COLLIDES if it
    fails); those still short of a need up to `exact_margin` are asked their exact
    distances. c is raised to every bound gained: a distance that falls short of the
    need still helps the halves, where a yes/no margin query would give nothing.
    """
    P = need.shape[0]
    ask = False
    for k in range(P):
        asked[k] = 0.0
        if _asked(need[k], c[k]):
            asked[k] = 1.0
            ask = True
    if not ask:
        return FREE
    callback.call(token, callback.DISTANCES, qm, asked)
    touching = False
    for k in range(P):
        if _asked(need[k], c[k]):
            c[k] = max(c[k], asked[k])
            touching = touching or _open(need[k], c[k])
    if touching:
        for k in range(P):
            asked[k] = 1.0 if _open(need[k], c[k]) else 0.0
        if callback.call(token, callback.PAIRS_VALID, qm, asked) == 0:
            return COLLIDES
    short = False
    for k in range(P):
        asked[k] = 0.0
        if _exact_short(need[k], c[k], exact_margin):
            asked[k] = 1.0
            short = True
    if short:
        callback.call(token, callback.EXACT_DISTANCES, qm, asked)
        for k in range(P):
            if _exact_short(need[k], c[k], exact_margin):
                c[k] = max(c[k], asked[k])
    return FREE


@numba.njit(cache=True)
def certify_motion(  # noqa: C901
    qa, d, Wm, tol, handoff, cap, jf, ji, sp, ix, of, ot, og, pr, wf, wb, token, exact_margin
):
    """The motion qa -> qa + d by conservative advancement on sphere distance bounds.

    Intervals are split in bisection (breadth-first) order. An interval whose endpoints'
    bounds c_a + c_b exceed how far its pairs can approach (Wm @ |dq|) is certified free;
    one whose motion bound is at most `tol` is accepted (its ends are checked states);
    one the spheres cannot certify before its bound falls to `handoff` is handed back,
    or, with a `token` (`callback`), finished here: its midpoints ask the exact level
    the distances of the pairs the spheres leave short (hulls, then the exact geometry
    for needs up to `exact_margin` [m], `CertifiedSegmentValidator`'s rule), and an
    exact check of the pairs whose hulls touch (`_finish`). A state the spheres cannot
    decide is recorded for the exact check.

    Returns (status, ts, hard, C): status COLLIDES if an inner sphere or the exact check
    proved a collision (at the end state or a midpoint), else FREE; ts (n,) the
    fractions of the states to check exactly (in order; t = 1 is the end state); hard
    (m, 4) the handed-back intervals (ta, tb, row of c_a in C, row of c_b in C), none
    with a token; C (rows, P) clearances >= 0.
    """  # pragma: no cover - compiled
    P = pr.shape[0]
    n = qa.shape[0]
    bfull = np.zeros(P)
    for k in range(P):
        for i in range(n):
            bfull[k] += Wm[k, i] * abs(d[i])
    C = np.empty((32, P))
    ts = np.empty(16)
    hard = np.empty((8, 4))
    nts = 0
    nhard = 0
    _state(qa, bfull, cap, False, jf, ji, sp, ix, of, ot, og, pr, wf, wb, C[0])  # qa: valid
    v = _state(qa + d, bfull, cap, False, jf, ji, sp, ix, of, ot, og, pr, wf, wb, C[1])
    if v == COLLIDES:
        return COLLIDES, ts[:0], hard[:0], C[:2]
    if v == UNDECIDED:
        ts[0] = 1.0
        nts = 1
    np.maximum(C[0], 0.0, C[0])
    np.maximum(C[1], 0.0, C[1])
    nrows = 2
    it = np.empty((16, 2))  # queue of intervals: (ta, tb)
    ir = np.empty((16, 2), dtype=np.int64)  # and the rows of their ends' clearances
    it[0, 0], it[0, 1], ir[0, 0], ir[0, 1] = 0.0, 1.0, 0, 1
    head, tail = 0, 1
    need = np.empty(P)
    margins = np.empty(P)
    qm = np.empty(n)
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
        finish = bmax <= handoff  # the spheres alone no longer certify this interval
        if finish and token == 0:
            if nhard == hard.shape[0]:
                hard = _grow_rows(hard, 2 * nhard)
            hard[nhard, 0], hard[nhard, 1], hard[nhard, 2], hard[nhard, 3] = ta, tb, ra, rb
            nhard += 1
            continue
        tm = 0.5 * (ta + tb)
        for i in range(n):
            qm[i] = qa[i] + tm * d[i]
        if nrows == C.shape[0]:
            C = _grow_rows(C, 2 * nrows)
        rm = nrows
        nrows += 1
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
            return COLLIDES, ts[:0], hard[:0], C[:nrows]
        if finish and _finish(qm, need, C[rm], margins, token, exact_margin) == COLLIDES:
            return COLLIDES, ts[:0], hard[:0], C[:nrows]
        if v == UNDECIDED and not finish:
            if nts == ts.shape[0]:
                ts = _grow(ts, 2 * nts)
            ts[nts] = tm
            nts += 1
        np.maximum(C[rm], 0.0, C[rm])
        if tail + 2 > it.shape[0]:
            it = _grow_rows(it, 2 * it.shape[0])
            ir2 = np.empty((2 * ir.shape[0], 2), dtype=np.int64)
            ir2[: ir.shape[0]] = ir
            ir = ir2
        it[tail, 0], it[tail, 1], ir[tail, 0], ir[tail, 1] = ta, tm, ra, rm
        it[tail + 1, 0], it[tail + 1, 1], ir[tail + 1, 0], ir[tail + 1, 1] = tm, tb, rm, rb
        tail += 2
    return FREE, ts[:nts], hard[:nhard], C[:nrows]


__all__ = [
    "BOUNDED",
    "BOX",
    "GRID",
    "GRID_COLUMNS",
    "COLLIDES",
    "CYLINDER",
    "FREE",
    "PRISMATIC",
    "PROVEN",
    "REVOLUTE",
    "ROOT",
    "SPHERE",
    "UNDECIDED",
    "bounds",
    "certify_motion",
    "decide_many",
    "decide_motion",
    "open_pairs",
    "forward_kinematics",
    "place",
    "point_obstacle",
    "scratch_sizes",
]
