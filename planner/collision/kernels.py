"""Compiled kernels of the sphere hierarchy: forward kinematics, sphere distances, decisions.

numba-compiled (cached on disk, so a process compiles them once per machine). Every
function takes plain arrays, packed by `planner.collision.hierarchy.SphereTables`:

- joints `jf` (J, 15) float: placement rotation (9, row-major), translation (3), axis (3);
  `ji` (J, 3) int: parent joint, type (0 root, 1 revolute, 2 prismatic), index in q;
- outer spheres `so` (S, 5): centre in the joint frame (3), radius, joint, sorted by
  group; groups `go` (Gr, 5): centre, radius, joint;
  `gsph` (Gr + 1,) sphere starts per group, `gg` (G + 1,) group starts per geometry;
  bounding spheres `gb` (G, 5) per geometry; inner spheres `si` (I, 5) with starts
  `gi` (G + 1,);
- obstacles `of` (K, 15): rotation (9), translation (3), size (3): box half extents,
  sphere (r, 0, 0), cylinder (r, half length, 0); `ot` (K,) kind 0 box, 1 sphere,
  2 cylinder;
- pairs `pr` (P, 4) int: geometry a, b (geometry or obstacle), 1 if b is an obstacle,
  1 if an inner sphere of a overlapping b proves a collision (see `hierarchy`).

Distances are signed: negative where spheres overlap. A pair's lower bound is the
smallest distance between its spheres: the true distance of the geometries is at least
that, because the outer spheres contain them.
"""

from __future__ import annotations

import numba
import numpy as np

BOX, SPHERE, CYLINDER = 0, 1, 2
ROOT, REVOLUTE, PRISMATIC = 0, 1, 2
FREE, UNDECIDED, COLLIDES = 1, 0, -1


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
        # T_parent * placement
        P = jf[j]
        for a in range(3):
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
def point_obstacle(px, py, pz, of, ot, k):  # pragma: no cover - compiled
    """Signed distance from a point to solid obstacle k (negative inside)."""
    dx, dy, dz = px - of[k, 9], py - of[k, 10], pz - of[k, 11]
    kind = ot[k]
    if kind == SPHERE:
        return np.sqrt(dx * dx + dy * dy + dz * dz) - of[k, 12]
    # into the obstacle frame: R^T d
    lx = of[k, 0] * dx + of[k, 3] * dy + of[k, 6] * dz
    ly = of[k, 1] * dx + of[k, 4] * dy + of[k, 7] * dz
    lz = of[k, 2] * dx + of[k, 5] * dy + of[k, 8] * dz
    if kind == BOX:
        qx = abs(lx) - of[k, 12]
        qy = abs(ly) - of[k, 13]
        qz = abs(lz) - of[k, 14]
        ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
        outside = np.sqrt(ox * ox + oy * oy + oz * oz)
        return outside + min(max(qx, max(qy, qz)), 0.0)
    # cylinder along z
    qr = np.sqrt(lx * lx + ly * ly) - of[k, 12]
    qa = abs(lz) - of[k, 13]
    orr, oa = max(qr, 0.0), max(qa, 0.0)
    return np.sqrt(orr * orr + oa * oa) + min(max(qr, qa), 0.0)


@numba.njit(cache=True, inline="always")
def _dist(a, b):  # pragma: no cover - compiled
    dx, dy, dz = a[0] - b[0], a[1] - b[1], a[2] - b[2]
    return np.sqrt(dx * dx + dy * dy + dz * dz)


@numba.njit(cache=True, inline="always")
def _place_one(sph, s, Rw, tw, out):  # pragma: no cover - compiled
    j = int(sph[s, 4])
    x, y, z = sph[s, 0], sph[s, 1], sph[s, 2]
    for a in range(3):
        out[s, a] = Rw[j, a, 0] * x + Rw[j, a, 1] * y + Rw[j, a, 2] * z + tw[j, a]


@numba.njit(cache=True)
def _groups_of(a, go, gg, Rw, tw, cg, gdone):  # pragma: no cover - compiled
    if not gdone[a]:
        for g in range(gg[a], gg[a + 1]):
            _place_one(go, g, Rw, tw, cg)
        gdone[a] = True


@numba.njit(cache=True)
def _spheres_of(g, so, gsph, Rw, tw, co, sdone):  # pragma: no cover - compiled
    if not sdone[g]:
        for s in range(gsph[g], gsph[g + 1]):
            _place_one(so, s, Rw, tw, co)
        sdone[g] = True


@numba.njit(cache=True)
def _refine_obstacle(a, k, best, W, so, go, gsph, gg, of, ot, stop):  # pragma: no cover
    """Smallest sphere distance of geometry a to obstacle k below `best` (groups first).

    With `stop`, returns as soon as a distance <= 0 is found (an overlap settles it).
    `W` holds the joint frames and the centres placed on demand (see `_work`).
    """
    Rw, tw, co, cg, gdone, sdone = W
    _groups_of(a, go, gg, Rw, tw, cg, gdone)
    for g in range(gg[a], gg[a + 1]):
        if point_obstacle(cg[g, 0], cg[g, 1], cg[g, 2], of, ot, k) - go[g, 3] >= best:
            continue
        _spheres_of(g, so, gsph, Rw, tw, co, sdone)
        for s in range(gsph[g], gsph[g + 1]):
            d = point_obstacle(co[s, 0], co[s, 1], co[s, 2], of, ot, k) - so[s, 3]
            if d < best:
                best = d
                if stop and best <= 0.0:
                    return best
    return best


@numba.njit(cache=True)
def _refine_self(a, b, best, W, so, go, gsph, gg, stop):  # pragma: no cover - compiled
    """Smallest sphere distance between geometries a and b below `best` (groups first)."""
    Rw, tw, co, cg, gdone, sdone = W
    _groups_of(a, go, gg, Rw, tw, cg, gdone)
    _groups_of(b, go, gg, Rw, tw, cg, gdone)
    for g in range(gg[a], gg[a + 1]):
        gx, gy, gz, gr = cg[g, 0], cg[g, 1], cg[g, 2], go[g, 3]
        for h in range(gg[b], gg[b + 1]):
            hx, hy, hz, hr = cg[h, 0], cg[h, 1], cg[h, 2], go[h, 3]
            dx, dy, dz = gx - hx, gy - hy, gz - hz
            if np.sqrt(dx * dx + dy * dy + dz * dz) - gr - hr >= best:
                continue
            _spheres_of(g, so, gsph, Rw, tw, co, sdone)
            _spheres_of(h, so, gsph, Rw, tw, co, sdone)
            for s in range(gsph[g], gsph[g + 1]):
                sx, sy, sz, sr = co[s, 0], co[s, 1], co[s, 2], so[s, 3]
                dx, dy, dz = sx - hx, sy - hy, sz - hz
                if np.sqrt(dx * dx + dy * dy + dz * dz) - sr - hr >= best:
                    continue
                for u in range(gsph[h], gsph[h + 1]):
                    dx, dy, dz = sx - co[u, 0], sy - co[u, 1], sz - co[u, 2]
                    d = np.sqrt(dx * dx + dy * dy + dz * dz) - sr - so[u, 3]
                    if d < best:
                        best = d
                        if stop and best <= 0.0:
                            return best
    return best


@numba.njit(cache=True)
def _refine(p, need, W, so, go, gsph, gg, of, ot, pr, stop):  # pragma: no cover - compiled
    """Pair p refined over its spheres up to `need` (see `bounds`)."""
    a, b = pr[p, 0], pr[p, 1]
    if pr[p, 2]:
        return _refine_obstacle(a, b, need, W, so, go, gsph, gg, of, ot, stop)
    return _refine_self(a, b, need, W, so, go, gsph, gg, stop)


@numba.njit(cache=True)
def _inner_hit(p, Rw, tw, si, gi, of, ot, pr):  # pragma: no cover - compiled
    """True if an inner sphere of pair p's robot body overlaps its obstacle (a proof)."""
    a, b = pr[p, 0], pr[p, 1]
    c = np.empty((1, 3))
    for s in range(gi[a], gi[a + 1]):
        j = int(si[s, 4])
        for k in range(3):
            c[0, k] = Rw[j, k, 0] * si[s, 0] + Rw[j, k, 1] * si[s, 1] + Rw[j, k, 2] * si[s, 2]
            c[0, k] += tw[j, k]
        if point_obstacle(c[0, 0], c[0, 1], c[0, 2], of, ot, b) < si[s, 3]:
            return True
    return False


@numba.njit(cache=True)
def _work(q, jf, ji, so, go, gb):  # pragma: no cover - compiled
    """Joint frames at q, bounding-sphere centres, and empty lazily-filled centre arrays."""
    J = jf.shape[0]
    Rw = np.empty((J, 3, 3))
    tw = np.empty((J, 3))
    forward_kinematics(q, jf, ji, Rw, tw)
    cb = np.empty((gb.shape[0], 3))
    place(gb, Rw, tw, cb)
    co = np.empty((so.shape[0], 3))
    cg = np.empty((go.shape[0], 3))
    gdone = np.zeros(gb.shape[0], dtype=np.bool_)
    sdone = np.zeros(go.shape[0], dtype=np.bool_)
    return (Rw, tw, co, cg, gdone, sdone), cb


@numba.njit(cache=True)
def decide(q, jf, ji, so, go, gsph, gg, gb, si, gi, of, ot, pr):  # pragma: no cover - compiled
    """FREE, COLLIDES or UNDECIDED: the sphere level's verdict on state q.

    FREE if every pair's outer spheres are apart, COLLIDES if an inner sphere proves a
    collision, else UNDECIDED (the exact check must answer). Once one pair overlaps,
    the others are only asked for a proof of collision. (The bounding-sphere test is
    written out here, not called: a call per pair costs more than the test.)
    """
    W, cb = _work(q, jf, ji, so, go, gb)
    Rw, tw = W[0], W[1]
    open_ = False
    for p in range(pr.shape[0]):
        a, b = pr[p, 0], pr[p, 1]
        if pr[p, 2]:
            d0 = point_obstacle(cb[a, 0], cb[a, 1], cb[a, 2], of, ot, b) - gb[a, 3]
        else:
            dx, dy, dz = cb[a, 0] - cb[b, 0], cb[a, 1] - cb[b, 1], cb[a, 2] - cb[b, 2]
            d0 = np.sqrt(dx * dx + dy * dy + dz * dz) - gb[a, 3] - gb[b, 3]
        if d0 > 0.0:
            continue
        if not open_ and _refine(p, 1e-12, W, so, go, gsph, gg, of, ot, pr, True) > 0.0:
            continue
        if pr[p, 3] and _inner_hit(p, Rw, tw, si, gi, of, ot, pr):
            return COLLIDES
        open_ = True
    return UNDECIDED if open_ else FREE


@numba.njit(cache=True)
def decide_many(Q, jf, ji, so, go, gsph, gg, gb, si, gi, of, ot, pr, out):  # pragma: no cover
    """`decide` for each row of Q (N, dof) into out (N,); stops after the first COLLIDES.

    Returns the number of rows decided (all of them, or up to the colliding one).
    """
    for n in range(Q.shape[0]):
        out[n] = decide(Q[n], jf, ji, so, go, gsph, gg, gb, si, gi, of, ot, pr)
        if out[n] == COLLIDES:
            return n + 1
    return Q.shape[0]


@numba.njit(cache=True)
def bounds(q, need, jf, ji, so, go, gsph, gg, gb, si, of, ot, pr, out):  # pragma: no cover
    """Lower bounds out (P,) of every pair's distance at q.

    The bounding spheres give d0; where d0 < need[p] the pair's sphere groups, then
    spheres, are searched for the smallest distance, skipping what cannot come below
    the best so far (which starts at need[p]: anything beyond it does not matter to
    the caller). Each result is at least d0 and at most the true sphere distance: a
    valid lower bound of the geometries' distance.
    """
    W, cb = _work(q, jf, ji, so, go, gb)
    for p in range(pr.shape[0]):
        a, b = pr[p, 0], pr[p, 1]
        if pr[p, 2]:
            d0 = point_obstacle(cb[a, 0], cb[a, 1], cb[a, 2], of, ot, b) - gb[a, 3]
        else:
            dx, dy, dz = cb[a, 0] - cb[b, 0], cb[a, 1] - cb[b, 1], cb[a, 2] - cb[b, 2]
            d0 = np.sqrt(dx * dx + dy * dy + dz * dz) - gb[a, 3] - gb[b, 3]
        if d0 >= need[p]:
            out[p] = d0
        else:
            out[p] = max(_refine(p, need[p], W, so, go, gsph, gg, of, ot, pr, False), d0)


@numba.njit(cache=True)
def _bounds_into(q, need, cap, jf, ji, so, go, gsph, gg, gb, si, gi, of, ot, pr, out):  # noqa
    """`bounds` with refinement capped at `cap`, then the inner-sphere proof.

    Returns COLLIDES if an inner sphere proves a collision where the outer spheres
    overlap, else FREE if every bound is positive, else UNDECIDED.
    """
    W, cb = _work(q, jf, ji, so, go, gb)
    verdict = FREE
    for p in range(pr.shape[0]):
        a, b = pr[p, 0], pr[p, 1]
        if pr[p, 2]:
            d0 = point_obstacle(cb[a, 0], cb[a, 1], cb[a, 2], of, ot, b) - gb[a, 3]
        else:
            dx, dy, dz = cb[a, 0] - cb[b, 0], cb[a, 1] - cb[b, 1], cb[a, 2] - cb[b, 2]
            d0 = np.sqrt(dx * dx + dy * dy + dz * dz) - gb[a, 3] - gb[b, 3]
        threshold = max(min(need[p], cap), 1e-12)
        if d0 >= threshold:
            out[p] = d0
            continue
        d = max(_refine(p, threshold, W, so, go, gsph, gg, of, ot, pr, False), d0)
        out[p] = d
        if d <= 0.0:
            if pr[p, 3] and _inner_hit(p, W[0], W[1], si, gi, of, ot, pr):
                return COLLIDES
            verdict = UNDECIDED
    return verdict


@numba.njit(cache=True)
def certify_motion(
    qa, d, Wm, tol, handoff, cap, jf, ji, so, go, gsph, gg, gb, si, gi, of, ot, pr
):  # pragma: no cover - compiled
    """The motion qa -> qa + d by conservative advancement on sphere distance bounds.

    Intervals are split in bisection (breadth-first) order. An interval whose endpoints'
    bounds c_a + c_b exceed how far its pairs can approach (Wm @ |dq|) is certified free;
    one whose motion bound is at most `tol` is accepted (its ends are checked states);
    one the spheres cannot certify before its bound falls to `handoff` is handed back.
    A midpoint the spheres cannot decide is recorded for the exact check.

    Returns (status, ts, hard, C): status COLLIDES if an inner sphere proved a collision
    (at the end state or a midpoint), else FREE; ts (n,) the fractions of the states to
    check exactly (in order; t = 1 is the end state); hard (m, 4) the handed-back
    intervals (ta, tb, row of c_a in C, row of c_b in C); C (rows, P) clearances.
    """
    P = pr.shape[0]
    bfull = Wm.dot(np.abs(d))
    rows = 64
    C = np.empty((rows, P))
    ts = np.empty(64)
    nts = 0
    hard = np.empty((16, 4))
    nhard = 0
    qb = qa + d
    if (
        _bounds_into(qa, bfull, cap, jf, ji, so, go, gsph, gg, gb, si, gi, of, ot, pr, C[0])
        == COLLIDES
    ):
        pass  # the start is assumed valid: its bounds are what matters
    v = _bounds_into(qb, bfull, cap, jf, ji, so, go, gsph, gg, gb, si, gi, of, ot, pr, C[1])
    if v == COLLIDES:
        return COLLIDES, ts[:0], hard[:0], C[:2]
    if v == UNDECIDED:
        ts[0] = 1.0
        nts = 1
    for k in range(P):
        C[0, k] = max(C[0, k], 0.0)
        C[1, k] = max(C[1, k], 0.0)
    nrows = 2
    qa_t = np.empty(16)
    qb_t = np.empty(16)
    ia = np.empty(16, dtype=np.int64)
    ib = np.empty(16, dtype=np.int64)
    qa_t[0], qb_t[0], ia[0], ib[0] = 0.0, 1.0, 0, 1
    head, tail = 0, 1
    need = np.empty(P)
    qm = np.empty(qa.shape[0])
    while head < tail:
        ta, tb, ra, rb = qa_t[head], qb_t[head], ia[head], ib[head]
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
        if bmax <= handoff:
            if nhard == hard.shape[0]:
                grown = np.empty((2 * nhard, 4))
                grown[:nhard] = hard
                hard = grown
            hard[nhard, 0], hard[nhard, 1] = ta, tb
            hard[nhard, 2], hard[nhard, 3] = ra, rb
            nhard += 1
            continue
        tm = 0.5 * (ta + tb)
        for i in range(qa.shape[0]):
            qm[i] = qa[i] + tm * d[i]
        for k in range(P):
            need[k] = max(0.5 * bfull[k] * span - min(C[ra, k], C[rb, k]), 0.0)
        if nrows == C.shape[0]:
            grown2 = np.empty((2 * nrows, P))
            grown2[:nrows] = C
            C = grown2
        rm = nrows
        nrows += 1
        v = _bounds_into(qm, need, cap, jf, ji, so, go, gsph, gg, gb, si, gi, of, ot, pr, C[rm])
        if v == COLLIDES:
            return COLLIDES, ts[:0], hard[:0], C[:nrows]
        if v == UNDECIDED:
            if nts == ts.shape[0]:
                grown3 = np.empty(2 * nts)
                grown3[:nts] = ts
                ts = grown3
            ts[nts] = tm
            nts += 1
        for k in range(P):
            C[rm, k] = max(C[rm, k], 0.0)
        if tail + 2 > qa_t.shape[0]:
            n2 = 2 * qa_t.shape[0]
            qa_t = _grow(qa_t, n2)
            qb_t = _grow(qb_t, n2)
            ia = _grow_int(ia, n2)
            ib = _grow_int(ib, n2)
        qa_t[tail], qb_t[tail], ia[tail], ib[tail] = ta, tm, ra, rm
        qa_t[tail + 1], qb_t[tail + 1], ia[tail + 1], ib[tail + 1] = tm, tb, rm, rb
        tail += 2
    return FREE, ts[:nts], hard[:nhard], C[:nrows]


@numba.njit(cache=True)
def _grow(a, n):  # pragma: no cover - compiled
    out = np.empty(n)
    out[: a.shape[0]] = a
    return out


@numba.njit(cache=True)
def _grow_int(a, n):  # pragma: no cover - compiled
    out = np.empty(n, dtype=np.int64)
    out[: a.shape[0]] = a
    return out


__all__ = [
    "BOX",
    "certify_motion",
    "COLLIDES",
    "CYLINDER",
    "FREE",
    "PRISMATIC",
    "REVOLUTE",
    "ROOT",
    "SPHERE",
    "UNDECIDED",
    "bounds",
    "decide",
    "decide_many",
    "forward_kinematics",
    "place",
    "point_obstacle",
]
