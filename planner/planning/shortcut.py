"""Path shortcutting and smoothing compiled next to the kernels: no Python call per candidate.

The same steps as `planner.planning.simplify` (greedy vertex reduction, random
shortcuts between points anywhere on the path, Chaikin corner cutting), with each
candidate segment checked without leaving compiled code:

- coarsely first, as the compiled RRT-Connect checks its motions (`rrt_connect`: the
  spheres decide the states in bisection order, the exact check the states they leave
  open), at `coarse_steps` planning steps: only a filter, since the certificate decides
  every candidate that passes it, so a coarser one changes no path, only which check
  rejects a colliding candidate (MBM Panda 700: 8 planning steps took a fifth off the
  simplification, the same paths);
- then certified by the kernels' conservative advancement (`kernels.certify_motion`,
  the rule of `planner.collision.certificate`, with the request's `CertificateRule`).

What the certificates already know is reused: a segment certified once is never
certified again (only chords between two points of the path are new, the pieces of old
segments on either side stay proven), and the certificate of a candidate may spend at
most `exact_budget` queries of the exact level and bound at most `state_budget` states
(a random shortcut gaining k times `budget_gain` of the path's length, k times as many).
A chord that grazes an obstacle needs hundreds of exact distances to certify down to the
tolerance; giving it up for the next candidate costs little length, and a candidate
given up is only rejected, never accepted, so every segment returned is certified by
the rule in full.

The work is set by path quality, not by the clock: a random shortcut is checked only
if it would shorten the path by at least `min_gain` of its length, and the shortcuts
stop once `patience` attempts in a row have not (or `patience_per_vertex` per vertex
the vertex reduction left, if more: MBM Fetch paths keep 10 where the Panda's keep 4,
and with the Panda's 20 attempts came out 7 % longer), or after `max_attempts` (shortcuts
between points anywhere on the path: Geraerts and Overmars, "Creating high-quality paths
for motion planning", IJRR 2007; corner cutting: Chaikin 1974). Random numbers are
numba's generator seeded by the plan's seed: the same seed gives the same path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.collision import CertificateRule, CompiledDecisions, PairClearance, callback
from planner.collision import kernels as K
from planner.collision.jit import compiled
from planner.planning.rrt_connect import CHECKS, _motion, assign

# counters (int64 array) the compiled loop keeps, after rrt_connect's three
# (CHECKS, FREE, COLLIDING): certificates asked, certificates given up at the budget
CERTIFICATES, GIVEN_UP, COARSE, CERTIFIED_STATES = 3, 4, 5, 6
NCOUNTERS = 7
EPS = 1e-9  # [rad] a shortcut shorter by less than this is no gain


@dataclass(frozen=True)
class ShortcutSettings:
    """Knobs of the compiled simplification (`simplify`)."""

    max_attempts: int = 300  # random shortcuts at most
    patience: int = 30  # stop after this many attempts in a row that gained nothing,
    patience_per_vertex: float = 6.0  # or this many per vertex left by vertex reduction
    min_gain: float = 0.004  # of the path's length: a shortcut gaining less is not checked
    smoothing_passes: int = 0  # Chaikin passes (each doubles the interior vertices)
    min_segment: float = 0.02  # [rad] corners closer than this to a neighbour are not cut
    exact_budget: int = 16  # exact queries one candidate's certificate may spend
    state_budget: int = 256  # states one candidate's certificate may bound
    budget_gain: float = 0.005  # of the path's length: a shortcut gaining k times this
    # may spend k times the budgets
    coarse_steps: float = 8.0  # the coarse filter's step, in planning steps (see the module)

    def __post_init__(self):
        for name in (
            "max_attempts",
            "patience",
            "smoothing_passes",
            "exact_budget",
            "state_budget",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"shortcut {name} must be an integer >= 0, got {v!r}")
        for name in ("min_gain", "min_segment", "budget_gain", "patience_per_vertex"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not v >= 0:
                raise ValueError(f"shortcut {name} must be a number >= 0, got {v!r}")
        v = self.coarse_steps
        if isinstance(v, bool) or not isinstance(v, int | float) or not v >= 1:
            raise ValueError(f"shortcut coarse_steps must be a number >= 1, got {v!r}")


class _BudgetedExact:
    """The checker's exact level for one certificate at a time, refusing once `left[0]` is spent.

    Refusing is conservative: a state query answers "collides" and a distance query
    the lower bound 0, so an exhausted certificate ends uncertified, never certified.
    """

    def __init__(self, checker: CompiledDecisions, left: np.ndarray):
        self.checker = checker
        self.left = left

    def exact_query(self, kind: int, q: np.ndarray, marks: np.ndarray, pairs: np.ndarray) -> int:
        """The checker's answer while the budget lasts (`CompiledDecisions.exact_query`)."""
        if self.left[0] <= 0:
            if kind == callback.DISTANCES or kind == callback.EXACT_DISTANCES:
                marks[pairs] = 0.0
                return 1
            return 0
        self.left[0] -= 1
        return self.checker.exact_query(kind, q, marks, pairs)


# -- the checks of one candidate -------------------------------------------------------


# The checks of a candidate and the steps are inlined into `run`: a compiled function of
# their own would optimise again all the kernels it calls (numba links every callee's
# code into each caller), seconds of the first compile per function.


@compiled(inline="always")
def _certified(qa, qb, fine, counters, scale):  # pragma: no cover - compiled
    """True if qa -> qb is certified (`kernels.certify_motion`) within the budgets.

    `fine` = (W, tol, handoff, cap, ka, token, exact_margin, left, budget, max_states):
    the pair motion weights, the rule, the refinement cap, the kernels' arrays
    (`decide_arrays`), the budgeted exact level's token, its counter, the exact queries
    and the states one certificate may spend.
    """
    W, tol, handoff, cap, ka, token, exact_margin, left, budget, max_states = fine
    jf, ji, sp, ix, of, ot, og, pr, wf, wb, _, _ = ka
    left[0] = int(budget * scale)
    status, _, T, _ = K.certify_motion(
        qa,
        qb - qa,
        W,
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
        int(max_states * scale) + 2,  # the midpoints allowed, after the two ends
        left,
    )
    states = T.shape[0]
    counters[CHECKS] += states
    counters[CERTIFIED_STATES] += states
    counters[CERTIFICATES] += 1
    if status == K.UNDECIDED:  # stopped at a budget
        counters[GIVEN_UP] += 1
    return status == K.FREE


@compiled(inline="always")
def _ok(qa, qb, coarse, work, fine, counters, scale):  # pragma: no cover - compiled
    """The coarse check (`rrt_connect._motion`), then the certificate (budgets x scale)."""
    counters[COARSE] += 1
    if not _motion(qa, qb, coarse, work):
        return False
    return _certified(qa, qb, fine, counters, scale)


# -- path geometry -----------------------------------------------------------------------


@compiled
def _length(a, b):  # pragma: no cover - compiled
    s = 0.0
    for i in range(a.shape[0]):
        e = b[i] - a[i]
        s += e * e
    return np.sqrt(s)


@compiled
def _arc(path, n):  # pragma: no cover - compiled
    """Cumulative arc lengths (n,) of path[:n]."""
    cum = np.zeros(n)
    for k in range(1, n):
        cum[k] = cum[k - 1] + _length(path[k - 1], path[k])
    return cum


@compiled
def _point_at(path, cum, n, s, out):  # pragma: no cover - compiled
    """The segment k holding arc length s of path[:n]; out = the point there."""
    k = np.searchsorted(cum[:n], s, side="right") - 1
    k = min(max(k, 0), n - 2)
    seg = cum[k + 1] - cum[k]
    t = 0.0 if seg <= 0.0 else (s - cum[k]) / seg
    for i in range(path.shape[1]):
        out[i] = path[k, i] + t * (path[k + 1, i] - path[k, i])
    return k


@compiled
def _deduplicated(path, n):  # pragma: no cover - compiled
    """path[:n] without repeats of the state before; returns the new count.

    Only exact repeats go: a segment between two kept states is then exactly one that
    was certified. A path of one repeated state keeps two.
    """
    m = 1
    for k in range(1, n):
        if _length(path[m - 1], path[k]) > 0.0:
            assign(path[m], path[k])
            m += 1
    if m == 1:
        assign(path[1], path[0])
        m = 2
    return m


# -- the steps -------------------------------------------------------------------------


@compiled(inline="always")
def _reduce_vertices(path, n, coarse, work, fine, counters):  # pragma: no cover - compiled
    """Greedy: from each kept vertex, jump to the farthest vertex it reaches directly."""
    out = np.empty((n, path.shape[1]))
    assign(out[0], path[0])
    m = 1
    i = 0
    while i < n - 1:
        j = n - 1
        while j > i + 1:
            if _ok(path[i], path[j], coarse, work, fine, counters, 1.0):
                break
            j -= 1
        assign(out[m], path[j])
        m += 1
        i = j
    for k in range(m):
        assign(path[k], out[k])
    return m


@compiled(inline="always")
def _shortcuts(path, n, opts, coarse, work, fine, counters):  # pragma: no cover - compiled
    """Random shortcuts between two points of the path, until they stop paying.

    The pieces p1 -> path[k1 + 1] and path[k2] -> p2 lie on certified segments: only the
    chord p1 -> p2 is new. Returns (path, count).
    """
    max_attempts, min_gain = int(opts[0]), opts[2]
    # a path with more corners takes more random draws to find its shortcuts
    patience = max(int(opts[1]), int(np.ceil(opts[6] * n)))
    dof = path.shape[1]
    p1, p2 = np.empty(dof), np.empty(dof)
    stall = 0
    for _ in range(max_attempts):
        if n < 3 or stall >= patience:
            break
        cum = _arc(path, n)
        total = cum[n - 1]
        if total <= 0.0:
            break
        a, b = np.random.random() * total, np.random.random() * total
        s1, s2 = min(a, b), max(a, b)
        k1 = _point_at(path, cum, n, s1, p1)
        k2 = _point_at(path, cum, n, s2, p2)
        stall += 1
        if k2 <= k1:  # both points on one segment: nothing to gain
            continue
        old = _length(p1, path[k1 + 1]) + (cum[k2] - cum[k1 + 1]) + _length(path[k2], p2)
        chord = _length(p1, p2)
        if chord >= old - EPS or old - chord < min_gain * total:
            continue  # not worth its checks
        # a chord that gains more may spend more on its certificate
        scale = max(1.0, (old - chord) / (opts[5] * total))
        if not _ok(p1, p2, coarse, work, fine, counters, scale):
            continue
        stall = 0
        # path[: k1 + 1], p1, p2, path[k2 + 1 :]
        tail = np.empty((n - k2 - 1, dof))
        for k in range(tail.shape[0]):
            assign(tail[k], path[k2 + 1 + k])
        m = k1 + 1
        assign(path[m], p1)
        assign(path[m + 1], p2)
        m += 2
        for k in range(tail.shape[0]):
            assign(path[m + k], tail[k])
        n = _deduplicated(path, m + tail.shape[0])
    return path, n


@compiled(inline="always")
def _smooth(path, n, passes, min_segment, coarse, work, fine, counters):  # pragma: no cover
    """Chaikin corner cutting: a corner becomes two points at 1/4 and 3/4 of its edges.

    out[-1] -> a and b -> next lie on the old edges: only a -> b is new. Returns
    (path, count).
    """
    dof = path.shape[1]
    a, b = np.empty(dof), np.empty(dof)
    for _ in range(passes):
        if n < 3:
            break
        out = np.empty((2 * n, dof))
        assign(out[0], path[0])
        m = 1
        for i in range(1, n - 1):
            for j in range(dof):
                a[j] = path[i, j] + 0.25 * (path[i - 1, j] - path[i, j])
                b[j] = path[i, j] + 0.25 * (path[i + 1, j] - path[i, j])
            short = min(_length(a, path[i]), _length(b, path[i])) < 0.25 * min_segment
            if not short and _ok(a, b, coarse, work, fine, counters, 1.0):
                assign(out[m], a)
                assign(out[m + 1], b)
                m += 2
            else:
                assign(out[m], path[i])
                m += 1
        assign(out[m], path[n - 1])
        m += 1
        path, n = out, m
    return path, n


@compiled
def run(path, opts, seed, coarse, work, fine, counters):  # pragma: no cover - compiled
    """Vertex reduction, random shortcuts, smoothing (see the module); returns the path.

    `opts` = (max_attempts, patience, min_gain, smoothing_passes, min_segment,
    budget_gain, patience_per_vertex).
    """
    np.random.seed(seed)
    n = path.shape[0]
    dof = path.shape[1]
    buf = np.empty((n + int(opts[0]) + 2, dof))  # a shortcut adds a state at most
    for k in range(n):
        assign(buf[k], path[k])
    n = _reduce_vertices(buf, n, coarse, work, fine, counters)
    buf, n = _shortcuts(buf, n, opts, coarse, work, fine, counters)
    buf, n = _smooth(buf, n, int(opts[3]), opts[4], coarse, work, fine, counters)
    out = np.empty((n, dof))
    for k in range(n):
        assign(out[k], buf[k])
    return out


@dataclass(frozen=True)
class ShortcutReport:
    """What one compiled simplification spent."""

    checks: int  # states checked, coarse and certified
    coarse: int  # candidates checked coarsely
    certificates: int  # candidates certified (or given up)
    given_up: int  # certificates that spent their exact budget
    certified_states: int  # states the certificates bounded


def _seed32(seed: int) -> int:
    return int((seed ^ (seed >> 32)) & 0xFFFFFFFF)


def simplify(
    checker: CompiledDecisions,
    path: np.ndarray,
    rule: CertificateRule,
    *,
    speed_bounds: np.ndarray,
    step: float,
    refine_cap: float,
    seed: int,
    settings: ShortcutSettings | None = None,
) -> tuple[np.ndarray, ShortcutReport]:
    """A shorter, smoother path between the same end points, every new segment certified.

    `checker` offers compiled decisions and pair clearance (its `motion_weights`); the
    robot has no continuous joints. `path` (N, dof) must be certified segment by segment
    under `rule`; `step` [m] of point motion is the planning step (the coarse check's is
    `settings.coarse_steps` of them; `speed_bounds` as for
    `rrt_connect.solve`), `refine_cap` the sphere refinement cap of the checker's
    certificates. The checker's counters count the checks.
    """
    if not isinstance(checker, PairClearance):
        raise TypeError(f"{type(checker).__name__} offers no pair clearance")
    settings = settings or ShortcutSettings()
    robot = checker.robot
    path = np.array(path, dtype=float)  # writeable: numba compiles read-only arrays as other types
    r = np.array(speed_bounds, dtype=float)
    counters = np.zeros(NCOUNTERS, dtype=np.int64)
    # no chord moves a point farther than the whole path does (triangle inequality)
    motion = float(np.sum(np.abs(np.diff(path, axis=0)) @ r))
    step = float(step) * settings.coarse_steps
    nb = int(np.ceil(motion / step)) + 2
    npairs = len(checker.pairs)
    dof = robot.dof
    work = (
        np.empty(nb),
        np.empty(5 * nb, dtype=np.int64),
        np.empty(dof),
        np.empty(dof),
        np.empty(dof),
        np.empty((nb, npairs)),
    )
    left = np.zeros(1, dtype=np.int64)
    handoff = rule.handoff if rule.finishes else 0.0
    opts = np.array(
        [
            settings.max_attempts,
            settings.patience,
            settings.min_gain,
            settings.smoothing_passes,
            settings.min_segment,
            settings.budget_gain,
            settings.patience_per_vertex,
        ],
        dtype=float,
    )
    budgeted = _BudgetedExact(checker, left)
    with callback.registered(checker) as token, callback.registered(budgeted) as fine_token:
        coarse = (
            np.zeros(dof, dtype=np.bool_),
            r,
            float(step),
            token,
            checker.decide_arrays,
            counters,
            np.arange(dof, dtype=np.int64),
        )
        fine = (
            checker.motion_weights,
            float(rule.tolerance),
            float(handoff),
            float(refine_cap),
            checker.decide_arrays,
            fine_token,
            float(rule.exact_margin),
            left,
            int(settings.exact_budget),
            int(settings.state_budget),
        )
        out = run(path, opts, _seed32(seed), coarse, work, fine, counters)
    checker.checks += int(counters[CHECKS])
    checker.decided_free += int(counters[1])
    checker.decided_colliding += int(counters[2])
    report = ShortcutReport(
        int(counters[CHECKS]),
        int(counters[COARSE]),
        int(counters[CERTIFICATES]),
        int(counters[GIVEN_UP]),
        int(counters[CERTIFIED_STATES]),
    )
    return out, report


def warm_up(checker: CompiledDecisions, rule: CertificateRule, refine_cap: float) -> None:
    """Load (or compile) the simplifier once, outside any timed call."""
    q = checker.robot.space.neutral()
    counts = checker.checks, checker.decided_free, checker.decided_colliding, checker.exact_checks
    path = np.vstack([q, q, q])
    r = np.ones(len(q))
    simplify(checker, path, rule, speed_bounds=r, step=0.05, refine_cap=refine_cap, seed=0)
    checker.checks, checker.decided_free, checker.decided_colliding, checker.exact_checks = counts


__all__ = ["ShortcutReport", "ShortcutSettings", "simplify", "warm_up"]
