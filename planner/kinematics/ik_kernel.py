"""The IK loop of `planner.kinematics.ik`, compiled: FK, Jacobian, step and restarts in one call.

The same algorithm as the Python loop of `IkSolver` (see that module): from a seed, Newton
steps `dq = W J^T (J W J^T + lambda^2 I)^-1 e` until |e| is below the tolerance, a step cap,
joint limits kept by an active set, and random restarts from the best of a few uniform
samples when an attempt stalls, until the time budget is spent. The error differs: here
`e = [p* - p; log3(R* R^T)]` in world axes with the world-aligned Jacobian of
`planner.kinematics.chain`, so |e| is exactly `hypot(|dp|, |dtheta|)` (the Python loop
drives the local `log6`, whose linear part couples rotation and translation); the iterates,
and so which point of the self-motion a solve ends on, differ. The compiled iteration costs
about a microsecond instead of tens (Pinocchio through Python), so the time budget buys
hundreds of restarts where the Python loop affords a few.

Methods (`METHOD_CODES`): `dls` (Chiaverini 1997: damped only near a singularity, faded
out as the error vanishes), `pinv` (least-norm, rank cutoff), `wpinv` (the same with joint
weights). Each first tries the Cholesky factorisation of `J W J^T`, whose inverse trace
bounds the smallest eigenvalue from below, and decomposes only when that bound does not
certify the undamped step. The random numbers are SplitMix64 (Steele et al. 2014), seeded
by the caller, so a call is reproducible given its seed and iteration budget.
"""

from __future__ import annotations

import numpy as np

from planner.collision.jit import compiled, perf_counter
from planner.kinematics.chain import chain_pose, chain_pose_jacobian

DLS, PINV, WPINV = 0, 1, 2
METHOD_CODES = {"dls": DLS, "pinv": PINV, "wpinv": WPINV}

# fparams
TOL2, MAX_STEP, EPS2, LAM2, ERR2, RCOND2 = range(6)
# iparams
MAX_ITERATIONS, STALL, CANDIDATES, RESTARTS, BUDGET, METHOD, ROWS = range(7)
# stats (out)
SOLVED, ITERATIONS, RESTART_COUNT, BEST_E2, POSITION_ERROR, ROTATION_ERROR = range(6)


@compiled(inline="always")
def _uniform(state):  # pragma: no cover - compiled
    """A uniform double in [0, 1) from the SplitMix64 state (1,) uint64, advanced in place."""
    z = state[0] + np.uint64(0x9E3779B97F4A7C15)
    state[0] = z
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@compiled
def pose_error(R, p, Rt, pt, e, rows):  # pragma: no cover - compiled
    """The error e (rows,) = [pt - p; log3(Rt R^T)], world axes (rows == 3: the position part).

    log3 by the angle atan2(|s|, c) of the skew part s and the cosine c, and near pi by the
    symmetric part's largest column (the axis), signed by s (Murray, Li and Sastry 1994).
    """
    e[0], e[1], e[2] = pt[0] - p[0], pt[1] - p[1], pt[2] - p[2]
    if rows == 3:
        return
    # E = Rt R^T
    E = np.empty((3, 3))
    for j in range(3):
        for k in range(3):
            E[j, k] = Rt[j, 0] * R[k, 0] + Rt[j, 1] * R[k, 1] + Rt[j, 2] * R[k, 2]
    sx = 0.5 * (E[2, 1] - E[1, 2])
    sy = 0.5 * (E[0, 2] - E[2, 0])
    sz = 0.5 * (E[1, 0] - E[0, 1])
    c = 0.5 * (E[0, 0] + E[1, 1] + E[2, 2] - 1.0)
    c = min(1.0, max(-1.0, c))
    sn = np.sqrt(sx * sx + sy * sy + sz * sz)
    theta = np.arctan2(sn, c)
    if c > -0.9:
        f = theta / sn if sn > 1e-12 else 1.0 + theta * theta / 6.0
        e[3], e[4], e[5] = f * sx, f * sy, f * sz
        return
    # near pi: (E + E^T) / 2 - c I = (1 - c) a a^T
    i = 0
    if E[1, 1] > E[i, i]:
        i = 1
    if E[2, 2] > E[i, i]:
        i = 2
    d = 1.0 - c
    ai = np.sqrt(max(E[i, i] - c, 0.0) / d)
    a = np.empty(3)
    for r in range(3):
        a[r] = ai if r == i else 0.5 * (E[r, i] + E[i, r]) / (d * ai)
    if a[0] * sx + a[1] * sy + a[2] * sz < 0.0:
        a[0], a[1], a[2] = -a[0], -a[1], -a[2]
    norm = np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    for r in range(3):
        e[3 + r] = theta * a[r] / norm


@compiled(inline="always")
def _cholesky(A, L, m):  # pragma: no cover - compiled
    """L (lower) with L L^T = A[:m, :m]; False if A is not positive definite."""
    for i in range(m):
        for j in range(i + 1):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                if not s > 0.0:
                    return False
                L[i, i] = np.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    return True


@compiled(inline="always")
def _inverse_trace(L, m):  # pragma: no cover - compiled
    """tr(A^-1) = |L^-1|_F^2, by forward substitution of the identity's columns."""
    total = 0.0
    x = np.empty(6)
    for c in range(m):
        for i in range(m):
            s = 1.0 if i == c else 0.0
            for k in range(i):
                s -= L[i, k] * x[k]
            x[i] = s / L[i, i]
            total += x[i] * x[i]
    return total


@compiled(inline="always")
def _cholesky_solve(L, b, y, m):  # pragma: no cover - compiled
    """Solve A y = b for y, with A = L L^T."""
    for i in range(m):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(m - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, m):
            s -= L[k, i] * y[k]
        y[i] = s / L[i, i]


@compiled(inline="always")
def _back(J, w, y, m, dq):  # pragma: no cover - compiled
    """The joint step dq = W J^T y."""
    for c in range(dq.shape[0]):
        s = 0.0
        for i in range(m):
            s += J[i, c] * y[i]
        dq[c] = w[c] * s


@compiled(inline="always")
def _smallest_eigenvalue(L, m, x, z):  # pragma: no cover - compiled
    """lambda_min of A = L L^T by inverse iteration (a few steps from a fixed start).

    The Rayleigh quotient bounds lambda_min from above, `1 / tr(A^-1)` from below; the
    estimate only sets the amount of damping, never whether a step is taken.
    """
    for i in range(m):
        x[i] = 1.0 + 0.1 * i
    rq = 0.0
    for _ in range(4):
        norm = 0.0
        for i in range(m):
            norm += x[i] * x[i]
        norm = np.sqrt(norm)
        for i in range(m):
            x[i] /= norm
        _cholesky_solve(L, x, z, m)  # z = A^-1 x
        xz = 0.0
        for i in range(m):
            xz += x[i] * z[i]
            x[i] = z[i]
        rq = 1.0 / xz if xz > 0.0 else 0.0
    return rq


@compiled
def _dls(J, e, w, m, fp, e2, tr, dq, A, L, y):  # pragma: no cover - compiled
    """The DLS step: undamped where `lambda_min(J W J^T) >= eps^2`, else Chiaverini's damping.

    `lambda^2 = (1 - sigma_min^2 / eps^2) lambda_max^2 min(1, |e|^2 / e_d^2)`, with
    sigma_min^2 from inverse iteration on the Cholesky factor (rank-deficient: sigma_min = 0).
    """
    x = np.empty(6)
    z = np.empty(6)
    eps2 = fp[EPS2]
    s0 = 0.0
    if _cholesky(A, L, m):
        t = _inverse_trace(L, m)
        if 0.0 < t * eps2 < 1.0:  # lambda_min >= 1 / tr(A^-1) > eps^2
            _cholesky_solve(L, e, y, m)
            _back(J, w, y, m, dq)
            return
        s0 = _smallest_eigenvalue(L, m, x, z)
    lam2 = 0.0
    if s0 < eps2:
        lam2 = (1.0 - s0 / eps2) * fp[LAM2] * min(1.0, e2 / fp[ERR2])
    lam2 = max(lam2, 1e-12 * tr)
    for i in range(m):
        A[i, i] += lam2
    if not _cholesky(A, L, m):  # only if J is all zeros
        for c in range(dq.shape[0]):
            dq[c] = 0.0
        return
    _cholesky_solve(L, e, y, m)
    _back(J, w, y, m, dq)


@compiled
def _step(J, e, w, m, method, fp, e2, dq, A, L, y):  # pragma: no cover - compiled
    """The joint step dq = W J^T (J W J^T + lambda^2 I)^+ e of the method.

    w (n,) is the diagonal of W (zero for joints held at a limit).
    """
    n = dq.shape[0]
    tr = 0.0
    for i in range(m):
        for j in range(i + 1):
            s = 0.0
            for c in range(n):
                s += J[i, c] * w[c] * J[j, c]
            A[i, j] = s
            A[j, i] = s
        tr += A[i, i]
    if method == DLS:
        _dls(J, e, w, m, fp, e2, tr, dq, A, L, y)
        return
    if _cholesky(A, L, m):
        t = _inverse_trace(L, m)
        if 0.0 < t * fp[RCOND2] * tr < 1.0:  # lambda_min >= 1 / tr(A^-1): no rank cutoff
            _cholesky_solve(L, e, y, m)
            _back(J, w, y, m, dq)
            return
    ev, U = np.linalg.eigh(A[:m, :m].copy())
    cut = fp[RCOND2] * ev[m - 1]
    for k in range(m):
        s = 0.0
        for i in range(m):
            s += U[i, k] * e[i]
        y[k] = s / ev[k] if ev[k] > cut else 0.0
    # dq = W J^T U y
    for c in range(n):
        s = 0.0
        for i in range(m):
            ui = 0.0
            for k in range(m):
                ui += U[i, k] * y[k]
            s += J[i, c] * ui
        dq[c] = w[c] * s


@compiled(inline="always")
def _cap(dq, max_step):  # pragma: no cover - compiled
    peak = 0.0
    for c in range(dq.shape[0]):
        peak = max(peak, abs(dq[c]))
    if peak > max_step:
        f = max_step / peak
        for c in range(dq.shape[0]):
            dq[c] *= f


@compiled
def solve_pose(  # pragma: no cover - compiled
    joints, kinds, tip, Rt, pt, bounds, weights, q0, fp, ip, state, deadline, q_out, stats
):
    """Solve one target (Rt (3, 3), pt (3,)) from q0; the best configuration into q_out.

    bounds (4, n): lower, upper, sampling lower, sampling upper. `state` (1,) uint64 seeds
    the restarts; `deadline` is a `time.perf_counter` value, read at every restart and
    every 32 iterations. q0 is clamped into the limits first (a non-finite q0: solved = -1);
    continuous joints (infinite limits) of q_out are wrapped into [-pi, pi). stats (6,):
    solved, iterations, restarts, best |e|^2, and the position [m] and rotation [rad] errors
    at q_out.
    """
    n = q0.shape[0]
    m = ip[ROWS]
    lo, hi, slo, shi = bounds[0], bounds[1], bounds[2], bounds[3]
    R = np.empty((3, 3))
    p = np.empty(3)
    J = np.empty((6, n))
    axes = np.empty((joints.shape[0], 6))
    e = np.empty(6)
    e_rest = np.empty(6)
    A = np.empty((6, 6))
    L = np.zeros((6, 6))
    y = np.empty(6)
    dq = np.empty(n)
    qn = np.empty(n)
    fixed = np.empty(n)
    w = np.empty(n)
    free = np.ones(n, dtype=np.bool_)
    cand = np.empty(n)
    q = q0.copy()
    for c in range(n):
        if not np.isfinite(q[c]):
            stats[SOLVED] = -1.0  # a seed with NaN or infinity: the caller reports it
            return
        q[c] = min(max(q[c], lo[c]), hi[c])
        q_out[c] = q[c]
    best_e2 = np.inf
    attempt_best = np.inf
    iterations = 0
    restarts = 0
    k = 0
    since = 0
    limited = False
    solved = False
    tol2, max_step = fp[TOL2], fp[MAX_STEP]
    method = ip[METHOD]
    while True:
        chain_pose_jacobian(q, joints, kinds, tip, R, p, J, axes)
        pose_error(R, p, Rt, pt, e, m)
        e2 = 0.0
        for i in range(m):
            e2 += e[i] * e[i]
        iterations += 1
        k += 1
        if e2 < best_e2:
            best_e2 = e2
            for c in range(n):
                q_out[c] = q[c]
        if e2 < 0.81 * attempt_best:
            attempt_best = e2
            since = 0
        else:
            since += 1
        if e2 < tol2:
            solved = True
            break
        if k > ip[MAX_ITERATIONS] or since >= ip[STALL]:
            if ip[RESTARTS] == 0 or iterations >= ip[BUDGET]:
                break
            if perf_counter() > deadline:
                break
            # restart from the best (least |e|) of a few uniform samples
            best_c = np.inf
            for _ in range(ip[CANDIDATES]):
                for c in range(n):
                    cand[c] = slo[c] + (shi[c] - slo[c]) * _uniform(state)
                if ip[CANDIDATES] > 1:
                    chain_pose(cand, joints, kinds, tip, R, p)
                    pose_error(R, p, Rt, pt, e_rest, m)
                    ec = 0.0
                    for i in range(m):
                        ec += e_rest[i] * e_rest[i]
                else:
                    ec = 0.0
                if ec < best_c:
                    best_c = ec
                    for c in range(n):
                        q[c] = cand[c]
            k = 0
            since = 0
            attempt_best = np.inf
            limited = False
            restarts += 1
            continue
        if iterations >= ip[BUDGET]:
            break
        if (iterations & 31) == 0:
            if perf_counter() > deadline:
                break
        # the step, with joint limits by an active set
        for c in range(n):
            w[c] = weights[c]
        if limited:
            # joints resting on a limit that the error pulls outward stay there
            held_any = False
            for c in range(n):
                g = 0.0
                for i in range(m):
                    g += J[i, c] * e[i]
                at_hi = q[c] >= hi[c]
                at_lo = q[c] <= lo[c]
                held = (at_hi and g > 0.0) or (at_lo and g < 0.0)
                free[c] = not held
                if held:
                    w[c] = 0.0
                    held_any = True
            if not held_any:
                limited = False
        else:
            for c in range(n):
                free[c] = True
        _step(J, e, w, m, method, fp, e2, dq, A, L, y)
        _cap(dq, max_step)
        out_any = False
        for c in range(n):
            qn[c] = q[c] + dq[c]
            if qn[c] < lo[c] or qn[c] > hi[c]:
                out_any = True
        if out_any:
            # the joints this step pushes past a limit stop there; the others take the rest
            for c in range(n):
                v = min(max(qn[c], lo[c]), hi[c])
                out = qn[c] < lo[c] or qn[c] > hi[c]
                fixed[c] = (v - q[c]) if out else 0.0
                if out:
                    free[c] = False
                    w[c] = 0.0
            for i in range(m):
                s = e[i]
                for c in range(n):
                    s -= J[i, c] * fixed[c]
                e_rest[i] = s
            _step(J, e_rest, w, m, method, fp, e2, dq, A, L, y)
            _cap(dq, max_step)
            for c in range(n):
                v = q[c] + fixed[c] + (dq[c] if free[c] else 0.0)
                qn[c] = min(max(v, lo[c]), hi[c])
            limited = True
        for c in range(n):
            q[c] = qn[c]
    for c in range(n):
        if lo[c] == -np.inf and hi[c] == np.inf:
            q_out[c] = (q_out[c] + np.pi) % (2.0 * np.pi) - np.pi
    chain_pose(q_out, joints, kinds, tip, R, p)
    pose_error(R, p, Rt, pt, e, m)
    stats[SOLVED] = 1.0 if solved else 0.0
    stats[ITERATIONS] = iterations
    stats[RESTART_COUNT] = restarts
    stats[BEST_E2] = best_e2
    stats[POSITION_ERROR] = np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    stats[ROTATION_ERROR] = np.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5]) if m == 6 else 0.0


__all__ = ["METHOD_CODES", "pose_error", "solve_pose"]
