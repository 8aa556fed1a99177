"""RRT-Connect compiled together with the sphere hierarchy: no Python call per motion.

OMPL's RRT-Connect asks Python about every motion it tries, and each call costs about
as much as the sphere checks behind it. This is the same algorithm (Kuffner and
LaValle 2000, as OMPL implements it: two trees, extend one by at most `range` towards
a uniform sample, then connect the other to the new state until it is trapped or
reaches it) written in numba next to the
kernels (`planner.collision.kernels`), so a motion is checked without leaving compiled
code:

- states are checked as `HierarchicalChecker.motion_states_valid` checks them: the end state,
  then the interior at `step` [m] of point motion in bisection order, each decided by
  the spheres where they can prove the answer;
- only the states they leave open go to the exact coal check, called back from
  compiled code (`planner.collision.callback`).

The verdicts are the exact check's, so it explores as OMPL's RRT-Connect does with the
same checker (with other random numbers: numba's generator, seeded by the plan's seed);
the pipeline certifies and simplifies its paths as any other.
Nearest neighbours are exact, from a kd-tree per tree (a linear scan cost more than the
collision checks once a tree holds a few thousand states). Used for a joint goal with the
sphere hierarchy (`RRTConnectSettings.compiled`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.collision import CompiledDecisions, callback
from planner.collision import kernels as K
from planner.collision.jit import compiled, perf_counter
from planner.planning.motion import fill_end_then_bisection
from planner.planning.planners import OMPL_EXPLORATION, Exploration

TRAPPED, ADVANCED, REACHED = 0, 1, 2
FOUND, STOPPED = 1, 0
# counters (int64 array) the compiled loop keeps: states checked, decided free by the
# spheres, decided colliding by the spheres (the exact checks count themselves)
CHECKS, FREE, COLLIDING = 0, 1, 2
CLOCK_EVERY = 32  # checks or iterations between two readings of the clock


@compiled(inline="always")
def _wrapped(e):  # pragma: no cover - compiled
    """An angle difference into [-pi, pi)."""
    return (e + np.pi) % (2.0 * np.pi) - np.pi


@compiled(inline="always")
def assign(dst, src):  # pragma: no cover - compiled
    """dst[:] = src for 1-D arrays, element by element.

    numba compiles a slice or row assignment's broadcast checks and error messages for
    every pair of array types it sees, seconds of the first compile in all.
    """
    for i in range(src.shape[0]):
        dst[i] = src[i]


@compiled
def _motion(qa, qb, cfg, work):  # pragma: no cover - compiled
    """True if the motion qa -> qb is collision-free at `step` [m] (qa assumed valid).

    `cfg` = (cont, r, step, token, ka, counters, sd): continuous joints, point-speed
    bounds, step, exact-check token, the kernels' arrays (`decide_arrays`), counters, the
    joints the kd-trees split on. `work` =
    (buf, ibuf, d, q, y, opened): scratch; `buf` (float), `ibuf` (int, five runs) and the
    rows of `opened` (one column per pair) hold at least the number of states of the
    longest motion tried. The exact check looks only at the pairs the spheres left open,
    the deepest overlap first (`kernels.open_pairs`).
    """
    cont, r, step, token, ka, counters, _ = cfg
    buf, ibuf, d, q, _, opened = work
    jf, ji, sp, ix, of, ot, og, pr, wf, wb, need, bound = ka
    dof = qa.shape[0]
    s = 0.0
    for i in range(dof):
        e = qb[i] - qa[i]
        if cont[i]:
            e = _wrapped(e)
        d[i] = e
        s += r[i] * abs(e)
    n = max(1, int(np.ceil(s / step)))
    N = buf.shape[0]
    ts = buf[:n]
    fill_end_then_bisection(n, ts, ibuf[N : 3 * N], ibuf[3 * N : 5 * N])
    und = ibuf[:N]
    done, m = K.decide_motion(
        qa, d, ts, need, jf, ji, sp, ix, of, ot, og, pr, wf, wb, bound, und, opened
    )
    counters[CHECKS] += done
    if m < 0:
        counters[COLLIDING] += 1
        counters[FREE] += done - 1
        return False
    counters[FREE] += done - m
    for k in range(m):
        t = ts[und[k]]
        for i in range(dof):
            q[i] = qa[i] + t * d[i]
        if callback.call(token, callback.OPEN_VALID, q, opened[k]) == 0:
            return False
    return True


@compiled(inline="always")
def _distance2(x, T, k, cont, best):  # pragma: no cover - compiled
    """Squared L2 distance x - T[k] (continuous joints wrapped); stops early past `best`."""
    s = 0.0
    for i in range(x.shape[0]):
        e = x[i] - T[k, i]
        if cont[i]:
            e = _wrapped(e)
        s += e * e
        if s >= best:
            break
    return s


@compiled
def _nearest(T, L, n, x, cont, sd, stack, bound):  # pragma: no cover - compiled
    """(index, distance) of the state of T[:n] nearest to x (L2, continuous joints wrapped).

    An exact search of the tree's kd-tree `L` (left, right, split; see `_insert`), which
    splits on the joints in `sd` only: a wrapped joint bounds nothing. Without such
    joints, a linear scan. `stack` (int) and `bound` (float) are scratch of n + 1
    entries: a depth-first search holds at most one entry per level; `bound[i]` is a
    lower bound on the squared distance to the subtree at `stack[i]`.
    """
    best, bi = np.inf, 0
    if sd.shape[0] == 0:
        for k in range(n):
            s = _distance2(x, T, k, cont, best)
            if s < best:
                best, bi = s, k
        return bi, np.sqrt(best)
    top = 0
    stack[0], bound[0] = 0, 0.0
    while top >= 0:
        k, b = stack[top], bound[top]
        top -= 1
        if b >= best:
            continue
        s = _distance2(x, T, k, cont, best)
        if s < best:
            best, bi = s, k
        dim = sd[L[k, 2]]
        gap = x[dim] - T[k, dim]
        near, far = (L[k, 0], L[k, 1]) if gap < 0.0 else (L[k, 1], L[k, 0])
        if far >= 0:
            top += 1
            stack[top], bound[top] = far, max(b, gap * gap)
        if near >= 0:
            top += 1
            stack[top], bound[top] = near, b
    return bi, np.sqrt(best)


@compiled
def _insert(T, L, i, sd):  # pragma: no cover - compiled
    """Add state i to the kd-tree L of T (node 0 its root; split joints cycle through sd)."""
    L[i, 0] = L[i, 1] = -1
    L[i, 2] = 0
    if i == 0 or sd.shape[0] == 0:
        return
    k = 0
    while True:
        dim = sd[L[k, 2]]
        side = 0 if T[i, dim] < T[k, dim] else 1
        c = L[k, side]
        if c < 0:
            L[k, side] = i
            L[i, 2] = (L[k, 2] + 1) % sd.shape[0]
            return
        k = c


# `_extend` and `_along` are inlined into `plan`: a compiled function of their own would
# optimise again the kernels `_motion` calls (numba links every callee's code into each
# caller), seconds of the first compile each.


@compiled(inline="always")
def _extend(T, P, L, ns, t, x, reach, cfg, work, nn):  # pragma: no cover - compiled
    """Grow tree t by at most `reach` towards x: (TRAPPED | ADVANCED | REACHED, new index).

    `nn` the nearest-neighbour scratch (`_nearest`'s stack and bound).
    """
    cont, sd = cfg[0], cfg[6]
    y = work[4]
    k, dist = _nearest(T[t], L[t], ns[t], x, cont, sd, nn[0], nn[1])
    qn = T[t, k]
    arrived = dist <= reach
    f = 1.0 if arrived else reach / dist
    for i in range(x.shape[0]):
        e = x[i] - qn[i]
        if cont[i]:
            e = _wrapped(e)
            y[i] = _wrapped(qn[i] + f * e)
        else:
            y[i] = qn[i] + f * e
    if arrived:
        for i in range(x.shape[0]):
            y[i] = x[i]
    if not _motion(qn, y, cfg, work):
        return TRAPPED, -1
    i = ns[t]
    assign(T[t, i], y)
    P[t, i] = k
    _insert(T[t], L[t], i, sd)
    ns[t] += 1
    return (REACHED if arrived else ADVANCED), i


@compiled
def _grown(T, P, L, cap):  # pragma: no cover - compiled
    """The trees' arrays with room for cap states each (copied element by element)."""
    T2 = np.empty((2, cap, T.shape[2]))
    P2 = np.empty((2, cap), dtype=np.int64)
    L2 = np.empty((2, cap, 3), dtype=np.int64)
    for t in range(2):
        for k in range(T.shape[1]):
            assign(T2[t, k], T[t, k])
            assign(L2[t, k], L[t, k])
            P2[t, k] = P[t, k]
    return T2, P2, L2


@compiled
def _chain(T, P, t, k):  # pragma: no cover - compiled
    """States of tree t from node k up to its root."""
    n = 0
    j = k
    while j >= 0:
        n += 1
        j = P[t, j]
    out = np.empty((n, T.shape[2]))
    j = k
    for m in range(n):
        assign(out[m], T[t, j])
        j = P[t, j]
    return out


@compiled(inline="always")
def _along(T, P, L, ns, a, ia, target, m, cfg, work):  # pragma: no cover - compiled
    """Grow tree a from node ia towards `target` in m equal motions (VAMP's connect).

    Each valid piece's end joins tree a; returns the node from which `target` itself was
    reached (the last piece ends exactly on it, not added), or -1 once a piece collides.
    Needs room for m more states.
    """
    cont, sd = cfg[0], cfg[6]
    y = work[4]
    dof = target.shape[0]
    prior = ia
    for j in range(1, m + 1):
        f = j / m
        for i in range(dof):
            e = target[i] - T[a, ia, i]
            if cont[i]:
                y[i] = _wrapped(T[a, ia, i] + f * _wrapped(e))
            else:
                y[i] = T[a, ia, i] + f * e
        if j == m:
            assign(y, target)
        if not _motion(T[a, prior], y, cfg, work):
            return -1
        if j == m:
            return prior
        k = ns[a]
        assign(T[a, k], y)
        P[a, k] = prior
        _insert(T[a], L[a], k, sd)
        ns[a] += 1
        prior = k
    return -1


@compiled
def _joined(T, P, ks, kg, shared):  # pragma: no cover - compiled
    """The path start -> goal through node ks of the start tree and kg of the goal tree.

    `shared`: the two are the same state, kept once.
    """
    head = _chain(T, P, 0, ks)  # goal side first
    tail = _chain(T, P, 1, kg)
    o = 1 if shared else 0
    nh = head.shape[0]
    path = np.empty((nh + tail.shape[0] - o, T.shape[2]))
    for m in range(nh):
        assign(path[m], head[nh - 1 - m])
    for m in range(o, tail.shape[0]):
        assign(path[nh + m - o], tail[m])
    return path


@compiled
def plan(start, goals, lower, upper, reach, seed, deadline, budget, cfg, opts):  # pragma: no cover
    """RRT-Connect from start to any of goals (G, dof) (see the module docstring).

    Samples in [lower, upper]. The goal tree has one root per goal (several goal
    configurations of one pose goal); a path ends at the root it connects to. Returns
    (status, path (N, dof) start to goal, states in the start tree, in the goal tree,
    iterations). Stops (STOPPED, empty path) at `deadline` (a `time.perf_counter` value)
    or once the checks counted reach `budget`. `cfg` as for `_motion`; `opts` the
    `Exploration` as (tree_ratio, direct, grow_connect); the direct motion is tried to
    each goal in order.
    """
    r, step, counters = cfg[1], cfg[2], cfg[5]
    dof = start.shape[0]
    ng = goals.shape[0]
    np.random.seed(seed)
    cap = 1024
    while cap < ng + 2:
        cap *= 2
    T = np.empty((2, cap, dof))
    P = np.empty((2, cap), dtype=np.int64)
    ns = np.ones(2, dtype=np.int64)
    ns[1] = ng
    assign(T[0, 0], start)
    P[0, 0] = -1
    L = np.empty((2, cap, 3), dtype=np.int64)  # kd-trees of the two trees (`_insert`)
    _insert(T[0], L[0], 0, cfg[6])
    for g in range(ng):
        assign(T[1, g], goals[g])
        P[1, g] = -1
        _insert(T[1], L[1], g, cfg[6])
    nn = (np.empty(cap + 1, dtype=np.int64), np.empty(cap + 1))  # `_nearest`'s scratch
    nb = int(np.ceil(np.sum(r) * reach / step)) + 2  # states of the longest motion tried
    d, q, y = np.empty(dof), np.empty(dof), np.empty(dof)
    npairs = cfg[4][7].shape[0]
    work = (np.empty(nb), np.empty(5 * nb, dtype=np.int64), d, q, y, np.empty((nb, npairs)))
    x, xc = np.empty(dof), np.empty(dof)
    ratio = opts[0]
    empty = np.empty((0, dof))
    for g in range(ng if opts[1] else 0):
        goal = goals[g]
        s = 0.0
        for i in range(dof):
            e = goal[i] - start[i]
            s += r[i] * abs(_wrapped(e) if cfg[0][i] else e)
        nd = int(np.ceil(s / step)) + 2  # the direct motion may be longer than the range
        wd = (np.empty(nd), np.empty(5 * nd, dtype=np.int64), d, q, y, np.empty((nd, npairs)))
        if _motion(start, goal, cfg, wd):
            path = np.empty((2, dof))
            assign(path[0], start)
            assign(path[1], goal)
            return FOUND, path, ns[0], ns[1], 0
    a = 0
    it = 0
    seen = (-CLOCK_EVERY, 0)  # (checks, iterations) when the clock was last read
    while True:
        # the clock every CLOCK_EVERY checks or iterations, at most that many checks late
        if counters[CHECKS] - seen[0] >= CLOCK_EVERY or it - seen[1] >= CLOCK_EVERY:
            seen = (counters[CHECKS], it)
            if perf_counter() > deadline:
                return STOPPED, empty, ns[0], ns[1], it
        if counters[CHECKS] >= budget:
            return STOPPED, empty, ns[0], ns[1], it
        it += 1
        for i in range(dof):
            x[i] = lower[i] + np.random.random() * (upper[i] - lower[i])
        if max(ns[0], ns[1]) + 2 > cap:
            cap *= 2
            T, P, L = _grown(T, P, L, cap)
            nn = (np.empty(cap + 1, dtype=np.int64), np.empty(cap + 1))
        st, ia = _extend(T, P, L, ns, a, x, reach, cfg, work, nn)
        b = 1 - a
        if (st == ADVANCED or st == REACHED) and opts[2]:
            # connect from the new state: tree a grows along the straight line to the
            # state of tree b nearest to it, in equal pieces of at most the range
            kb, dist = _nearest(T[b], L[b], ns[b], T[a, ia], cfg[0], cfg[6], nn[0], nn[1])
            m = max(1, int(np.ceil(dist / reach)))
            while ns[a] + m + 2 > cap:
                cap *= 2
                T, P, L = _grown(T, P, L, cap)
                nn = (np.empty(cap + 1, dtype=np.int64), np.empty(cap + 1))
            ja = _along(T, P, L, ns, a, ia, T[b, kb], m, cfg, work)
            if ja >= 0:
                ks, kg = (ja, kb) if a == 0 else (kb, ja)
                return FOUND, _joined(T, P, ks, kg, False), ns[0], ns[1], it
        elif st == ADVANCED or st == REACHED:
            assign(xc, T[a, ia])
            while True:
                if ns[b] + 2 > cap:
                    cap *= 2
                    T, P, L = _grown(T, P, L, cap)
                    nn = (np.empty(cap + 1, dtype=np.int64), np.empty(cap + 1))
                sb, ib = _extend(T, P, L, ns, b, xc, reach, cfg, work, nn)
                if sb != ADVANCED:
                    break
            if sb == REACHED:
                ks, kg = (ia, ib) if a == 0 else (ib, ia)
                return FOUND, _joined(T, P, ks, kg, True), ns[0], ns[1], it
        # balanced trees: keep growing this tree while the other holds more than
        # (1 + ratio) times its states; else (and without balancing) alternate
        if ratio <= 0.0 or ns[b] < (1.0 + ratio) * ns[a]:
            a = b


@dataclass(frozen=True)
class Solution:
    """What one compiled RRT-Connect run found: the path (None if stopped) and its trees."""

    path: np.ndarray | None
    start_tree: int
    goal_tree: int
    iterations: int


def _seed32(seed: int) -> int:
    return int((seed ^ (seed >> 32)) & 0xFFFFFFFF)


def solve(
    checker: CompiledDecisions,
    start: np.ndarray,
    goal: np.ndarray,
    *,
    speed_bounds: np.ndarray,
    step: float,
    reach: float,
    seed: int,
    deadline: float,
    budget: int | None = None,
    exploration: Exploration = OMPL_EXPLORATION,
) -> Solution:
    """RRT-Connect start -> goal with `checker`'s spheres and exact check (see the module).

    `goal` is one configuration (dof,) or several (G, dof), the roots of the goal tree
    (a pose goal's sampled configurations, the cheapest first: the direct motion tries
    them in order); the path ends at the one it reaches.

    `step` [m] of point motion between checked states (`speed_bounds` r: a motion dq
    moves no robot point more than r @ |dq|), `reach` [rad] the longest
    extension, `deadline` a `time.perf_counter()` value, `budget` a cap on checks,
    `exploration` the departures from OMPL's algorithm (`Exploration`). The
    checker's counters count this run's checks as `motion_states_valid` counts them.
    """
    space = checker.robot.space
    from_robot = space.sampling_lower, space.sampling_upper  # continuous joints: [-pi, pi]
    counters = np.zeros(3, dtype=np.int64)
    with callback.registered(checker) as token:
        cfg = (
            np.array(space.continuous, dtype=np.bool_),
            np.array(speed_bounds, dtype=float),
            float(step),
            token,
            checker.decide_arrays,
            counters,
            np.flatnonzero(~space.continuous).astype(np.int64),  # kd-tree split joints
        )
        status, path, n0, n1, it = plan(
            # writeable copies: numba compiles read-only arrays as other types
            np.array(start, dtype=float),
            np.array(goal, dtype=float).reshape(-1, len(start)),
            np.array(from_robot[0], dtype=float),
            np.array(from_robot[1], dtype=float),
            float(reach),
            _seed32(seed),
            float(deadline),
            np.iinfo(np.int64).max if budget is None else int(budget),
            cfg,
            np.array(
                [exploration.tree_ratio, float(exploration.direct), float(exploration.grow_connect)]
            ),
        )
    checker.checks += int(counters[CHECKS])
    checker.decided_free += int(counters[FREE])
    checker.decided_colliding += int(counters[COLLIDING])
    return Solution(path if status == FOUND else None, int(n0), int(n1), int(it))


def warm_up(checker: CompiledDecisions) -> None:
    """Load (or compile) the planner once, outside any timed call: a run that stops at once."""
    q = checker.robot.space.neutral()
    checks = checker.checks
    r = np.ones(len(q))
    solve(checker, q, q, speed_bounds=r, step=0.05, reach=1.0, seed=0, deadline=-np.inf)
    checker.checks = checks


__all__ = ["Solution", "solve", "warm_up"]
