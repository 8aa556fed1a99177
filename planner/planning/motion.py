"""Motion validation: straight joint-space segments checked at a resolution set by geometry.

A segment is discretised so that no point of the robot moves more than `step` [m]
between two checked states. The bound on point motion is

    |dp| <= sum_i r_i |dq_i|,

with r_i an upper bound on the distance from joint i's origin to any point of the
bodies it carries (1 for a prismatic joint). States are checked in bisection order
(van der Corput): a colliding segment is usually rejected after a few checks, which
is what a sampling planner needs ("testing path segment" in the notes, as opposed to
the sequential order that finds the first collision).
"""

from __future__ import annotations

import math
import time
import weakref
from collections.abc import Callable
from functools import lru_cache

import numba
import numpy as np

from planner.model.robot import Robot

# Per robot, computed once (a plan call would otherwise spend about 2 ms on them):
# robot -> read-only arrays; weak keys, so a robot that goes takes its entries along.
_SPEED_BOUNDS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_JOINT_RADII: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def point_speed_bounds(robot: Robot) -> np.ndarray:
    """R (dof,): r_i bounds the speed of any robot point per unit speed of joint i [m/rad].

    Computed once per robot from the model: link offsets along the chain, prismatic
    travel, and the bounding sphere of each collision geometry. Configuration-independent.
    """
    if robot not in _SPEED_BOUNDS:
        _SPEED_BOUNDS[robot] = _frozen(_point_speed_bounds(robot))
    return _SPEED_BOUNDS[robot]


def _point_speed_bounds(robot: Robot) -> np.ndarray:
    model = robot.model
    gm = robot.collision_model
    nj = model.njoints
    travel = np.zeros(nj)  # prismatic travel of each joint
    revolute = np.zeros(nj, dtype=bool)
    for j in robot.joints:
        jid = model.getJointId(j.name)
        if j.kind == "prismatic":
            travel[jid] = max(abs(j.lower), abs(j.upper))
        else:
            revolute[jid] = True
    # reach[j]: farthest point of the geometry carried directly by joint j, from j's origin
    reach = np.zeros(nj)
    for g in gm.geometryObjects:
        geo = g.geometry.clone()  # never touch shared geometry: live broad phases cache it
        geo.computeLocalAABB()
        centre = g.placement.act(np.asarray(geo.aabb_center, dtype=float))
        reach[g.parentJoint] = max(reach[g.parentJoint], np.linalg.norm(centre) + geo.aabb_radius)
    parents = list(model.parents)
    r = np.zeros(robot.dof)
    for i, jnt in enumerate(robot.joints):
        jid = model.getJointId(jnt.name)
        if jnt.kind == "prismatic":
            r[i] = 1.0
            continue
        best = reach[jid]
        for k in range(jid + 1, nj):
            # walk up from k to jid, summing offsets; skip joints not in jid's subtree
            dist, a, inside = 0.0, k, False
            while a > 0:
                dist += np.linalg.norm(model.jointPlacements[a].translation) + travel[a]
                a = parents[a]
                if a == jid:
                    inside = True
                    break
            if inside:
                best = max(best, dist + reach[k])
        r[i] = best
    return r


def expected_point_motion(robot: Robot) -> float:
    """Mean of `R @ |u|` over unit joint directions u [m/rad].

    How far a robot point may move per radian of joint-space motion, on average over
    directions (`point_speed_bounds` R).

    `E|u_i|` is the same for every joint, `sqrt(2 / pi) / sqrt(n)` asymptotically; the
    exact value for n joints is Gamma(n/2) / (sqrt(pi) Gamma((n+1)/2)).
    """
    n = robot.dof
    e = math.exp(math.lgamma(n / 2) - math.lgamma((n + 1) / 2)) / math.sqrt(math.pi)
    return float(point_speed_bounds(robot).sum() * e)


def geometry_joint_radii(robot: Robot) -> np.ndarray:
    """Rho (ngeoms, dof): rho[g, i] bounds the distance from joint i's origin to geometry g.

    Zero where joint i does not carry g; 1 for a prismatic joint that carries g (its
    points move exactly as far as the joint). Computed once per robot.
    """
    if robot not in _JOINT_RADII:
        _JOINT_RADII[robot] = _frozen(_geometry_joint_radii(robot))
    return _JOINT_RADII[robot]


def _geometry_joint_radii(robot: Robot) -> np.ndarray:
    model = robot.model
    gm = robot.collision_model
    nj = model.njoints
    parents = list(model.parents)
    travel = np.zeros(nj)
    for j in robot.joints:
        if j.kind == "prismatic":
            travel[model.getJointId(j.name)] = max(abs(j.lower), abs(j.upper))
    col = {model.getJointId(j.name): i for i, j in enumerate(robot.joints)}
    kinds = [j.kind for j in robot.joints]
    rho = np.zeros((len(gm.geometryObjects), robot.dof))
    for gi, g in enumerate(gm.geometryObjects):
        geo = g.geometry.clone()  # never touch shared geometry: live broad phases cache it
        geo.computeLocalAABB()
        centre = g.placement.act(np.asarray(geo.aabb_center, dtype=float))
        dist = float(np.linalg.norm(centre) + geo.aabb_radius)  # from the carrying joint
        a = g.parentJoint
        while a > 0:
            if a in col:
                i = col[a]
                rho[gi, i] = 1.0 if kinds[i] == "prismatic" else dist
            dist += float(np.linalg.norm(model.jointPlacements[a].translation)) + travel[a]
            a = parents[a]
    return rho


def pair_motion_weights(robot: Robot, pairs) -> np.ndarray:
    """W (npairs, dof): the distance of pair k changes by at most W[k] @ |dq| for a motion dq.

    A robot-obstacle pair moves with every joint that carries the robot body. For two
    robot bodies, joints that carry both move them rigidly together and drop out.
    """
    rho = geometry_joint_radii(robot)
    if not len(pairs):
        return np.zeros((0, robot.dof))
    a = np.array([p.a for p in pairs])
    b = np.array([p.b for p in pairs])
    obstacle = np.array([p.b_is_obstacle for p in pairs])
    ra = rho[a]
    rb = np.where(obstacle[:, None], 0.0, rho[np.where(obstacle, 0, b)])
    ca, cb = ra > 0, rb > 0
    # an obstacle carries nothing (rb = 0): the robot body's joints all count
    return np.where(ca & ~cb, ra, 0.0) + np.where(cb & ~ca, rb, 0.0)


@numba.njit(cache=True)
def fill_end_then_bisection(n, out, lo, hi):  # pragma: no cover - compiled
    """out[:n] = 1 (the end state), then k/n for k = 1..n-1 in bisection order; returns n.

    Breadth-first midpoints: `lo` and `hi` (int, at least 2 n entries) hold the queue
    of intervals. Compiled, so that compiled planners (`planner.planning.rrt_connect`)
    order their states exactly as `SegmentValidator` does.
    """
    out[0] = 1.0
    m, head, tail = 1, 0, 1
    lo[0], hi[0] = 0, n
    while head < tail:
        a, b = lo[head], hi[head]
        head += 1
        if b - a < 2:
            continue
        mid = (a + b) // 2
        out[m] = mid / n
        m += 1
        lo[tail], hi[tail], lo[tail + 1], hi[tail + 1] = a, mid, mid, b
        tail += 2
    return m


@lru_cache(maxsize=4096)
def _end_then_bisection(n: int) -> np.ndarray:
    """1 (the end state), then the interior fractions k/n in bisection order."""
    n = max(int(n), 1)
    out = np.empty(n)
    fill_end_then_bisection(n, out, np.empty(2 * n, np.int64), np.empty(2 * n, np.int64))
    out.flags.writeable = False
    return out


def bisection_order(n: int) -> np.ndarray:
    """Fractions k/n, k = 1..n-1, in bisection (breadth-first midpoint) order."""
    return _end_then_bisection(n)[1:]


class SegmentValidator:
    """Checks straight segments qa -> qb with at most `step` [m] of point motion per check."""

    def __init__(
        self,
        robot: Robot,
        is_valid: Callable[[np.ndarray], bool],
        step: float,
        *,
        speed_bounds: np.ndarray | None = None,
        motion_valid: Callable[[np.ndarray, np.ndarray, np.ndarray], bool] | None = None,
    ):
        if not step > 0:
            raise ValueError(f"step must be positive, got {step}")
        self.robot = robot
        self.is_valid = is_valid
        # batch: motion_valid(qa, d, ts) is True if every qa + t d, t in ts, is valid
        self.motion_valid = motion_valid
        self.step = float(step)
        self.r = point_speed_bounds(robot) if speed_bounds is None else speed_bounds
        self._diff = robot.difference

    def states(self, qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
        """Interior states (n-1, dof) of the segment, in bisection order."""
        d = self._diff(qa, qb)
        n = max(1, int(np.ceil(float(self.r @ np.abs(d)) / self.step)))
        return qa + bisection_order(n)[:, None] * d

    def check(
        self,
        qa: np.ndarray,
        qb: np.ndarray,
        *,
        check_end: bool = True,
        deadline: float | None = None,
    ) -> bool:
        """True if the end state and every interior state are valid (start assumed valid).

        Past `deadline` (a `time.perf_counter()` value) the check gives up and says False.
        With a batch check (`motion_valid`) the states go in one call, end state first.
        """
        if self.motion_valid is not None:
            if deadline is not None and time.perf_counter() > deadline:
                return False
            d = self._diff(qa, qb)
            n = max(1, int(np.ceil(float(self.r @ np.abs(d)) / self.step)))
            return self.motion_valid(
                qa, d, _end_then_bisection(n) if check_end else bisection_order(n)
            )
        if check_end and not self.is_valid(qb):
            return False
        valid = self.is_valid
        for k, q in enumerate(self.states(qa, qb)):
            if not valid(q):
                return False
            if deadline is not None and not k % 16 and time.perf_counter() > deadline:
                return False
        return True


class CertifiedSegmentValidator:
    """Checks segments with a clearance certificate, by collision queries with margins.

    For pair k, W[k] @ |dq| bounds how much its distance can shrink over a motion dq.
    If state qm is collision-free with security margin m[k] on every pair, the pair
    stays apart over any motion from qm with W[k] @ |dq| <= m[k]. An interval between
    states with certified margins c_a, c_b is free if c_a + c_b >= W @ |q_b - q_a|
    (conservative advancement, Schwarzer, Saha and Latombe 2005, with margins in place
    of distance queries: a margin query costs one collision check, a mesh distance
    query a hundred).

    Intervals are split in bisection order; the midpoint is asked for exactly the margin
    that certifies both halves, and if it cannot have it, checked for plain validity.
    Splitting stops when an interval's bound falls below `tolerance` [m]: with
    `tolerance` ~ 1e-4 the segment is certified up to that motion; with the planning
    step it is a discrete check that skips stretches of clear space.

    Where the hulls cannot give a midpoint its margin but the midpoint is valid, the
    margin is asked of the exact geometry, if it is at most `exact_margin` [m]: a hull
    spans the gap between a hand's fingers, where grasped objects sit, so near a grasp
    the hulls alone would split down to `tolerance`; larger margins that the hulls miss
    the exact geometry nearly always misses too, and each such query costs a mesh check
    (`MotionCheckSettings.exact_margin`).
    """

    def __init__(
        self,
        robot: Robot,
        checker,
        weights: np.ndarray,
        tolerance: float,
        *,
        exact_margin: float = 0.02,  # [m] largest margin asked of the exact geometry
        handoff: float = 0.02,  # [m] sphere kernel: intervals it leaves open at this bound
        cap: float = 0.05,  # [m] sphere kernel: pairs farther apart keep their coarse bound
    ):
        if not tolerance > 0:
            raise ValueError(f"tolerance must be positive, got {tolerance}")
        self.robot = robot
        self.checker = checker
        self.is_valid = checker.is_valid
        # a checker with distance lower bounds (the sphere hierarchy) answers most margins
        # itself; the margin queries then go to its exact level for what it leaves short
        self._bounds = getattr(checker, "clearance_bounds", None)
        self._kernel = getattr(checker, "certify_motion", None)
        self._with_margins = getattr(checker, "exact_margins", checker.is_valid_with_margins)
        # the same for only the pairs the sphere bounds leave short (the rest are proven)
        self._open_margins = getattr(checker, "open_margins", None)
        self.W = np.ascontiguousarray(weights, dtype=float)
        self.step = float(tolerance)
        self.handoff = float(handoff)
        self.cap = float(cap)
        self._diff = robot.difference
        self._zero = np.zeros(len(self.W))
        self.exact_margin = float(exact_margin)

    def check(
        self,
        qa: np.ndarray,
        qb: np.ndarray,
        *,
        check_end: bool = True,
        deadline: float | None = None,
    ) -> bool:
        """True if the motion qa -> qb is certified free (qa assumed valid).

        Past `deadline` (a `time.perf_counter()` value) the check gives up and says False.
        With the sphere hierarchy, one compiled call certifies what the spheres can; the
        states they cannot decide go to the exact check and the intervals they cannot
        certify to the margin queries below.
        """
        if self._kernel is not None:
            return self._check_kernel(qa, qb, deadline)
        if check_end and not self.is_valid(qb):
            return False
        d = self._diff(qa, qb)
        b_full = self.W @ np.abs(d)
        return self._intervals(qa, d, b_full, [(0.0, 1.0, self._zero, self._zero)], deadline)

    def _check_kernel(self, qa: np.ndarray, qb: np.ndarray, deadline: float | None) -> bool:
        d = self._diff(qa, qb)
        handoff = self.handoff if self.handoff > self.step else 0.0
        status, ts, hard, C = self._kernel(
            qa, d, self.W, self.step, handoff, self.cap, exact_margin=self.exact_margin
        )
        if status < 0:
            return False
        exact = self.checker.exact_is_valid
        for t in ts:
            if not exact(qa + t * d):
                return False
        if not len(hard):
            return True
        b_full = self.W @ np.abs(d)
        queue = [(float(ta), float(tb), C[int(ra)], C[int(rb)]) for ta, tb, ra, rb in hard]
        return self._intervals(qa, d, b_full, queue, deadline)

    def _intervals(self, qa, d, b_full, queue, deadline) -> bool:
        """Conservative advancement over the queued intervals (ta, tb, c_a, c_b)."""
        tol = self.step
        zero = self._zero
        bounds = self._bounds
        head = 0
        while head < len(queue):
            if deadline is not None and not head % 16 and time.perf_counter() > deadline:
                return False
            ta, tb, ca, cb = queue[head]
            head += 1
            b = b_full * (tb - ta)
            if b.max() <= tol or np.all(ca + cb >= b):
                continue
            tm = 0.5 * (ta + tb)
            qm = qa + tm * d
            need = np.maximum(0.5 * b - np.minimum(ca, cb), 0.0)
            cm = zero
            margins = self._with_margins
            if bounds is not None:
                lb = bounds(qm, need)
                if np.all(lb >= need):
                    continue  # the spheres certify both halves
                cm = np.maximum(lb, 0.0)
                need = np.where(lb >= need, 0.0, need)  # ask the rest only what they lack
                if self._open_margins is not None:
                    margins = self._open_margins  # the pairs set to 0 are proven apart
            if margins(qm, need):
                continue  # ca + need >= b/2 and need + cb >= b/2: both halves certified
            if not self.is_valid(qm):
                return False
            if need.max() <= self.exact_margin and margins(qm, need, exact=True):
                continue  # the hulls were too coarse here; the exact geometry has the room
            queue.append((ta, tm, ca, cm))
            queue.append((tm, tb, cm, cb))
        return True


def path_length(robot: Robot, path: np.ndarray) -> float:
    """Sum of L2 joint-space segment lengths [rad] (continuous joints the short way)."""
    if len(path) < 2:
        return 0.0
    steps = robot.difference(path[:-1], path[1:])
    return float(np.linalg.norm(steps, axis=1).sum())


def interpolate_path(robot: Robot, path: np.ndarray, max_step: float) -> np.ndarray:
    """The path with every segment cut so that no joint-space step exceeds `max_step` (L2)."""
    out = [path[0]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        d = robot.difference(a, b)
        n = max(1, int(np.ceil(np.linalg.norm(d) / max_step)))
        for k in range(1, n + 1):
            out.append(a + d * (k / n))
    return robot.wrap(np.array(out))


__all__ = [
    "CertifiedSegmentValidator",
    "SegmentValidator",
    "geometry_joint_radii",
    "pair_motion_weights",
    "bisection_order",
    "fill_end_then_bisection",
    "interpolate_path",
    "path_length",
    "point_speed_bounds",
]
