"""Motion validation: straight joint-space segments checked at a resolution set by geometry.

A segment is discretised so that no point of the robot moves more than `step` [m]
between two checked states. The bound on point motion is

    |dp| <= sum_i r_i |dq_i|,

with r_i an upper bound on the distance from joint i's origin to any point of the
bodies it carries (1 for a prismatic joint). States are checked in bisection order
(van der Corput): a colliding segment is usually rejected after a few checks, which
is what a sampling planner needs, where the sequential order finds the first collision
(LaValle, "Planning Algorithms", 2006, Sec. 5.3.4).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import lru_cache

import numpy as np

from planner.collision import MotionCertification
from planner.collision.certificate import CertificateRule, MotionVerdict
from planner.collision.jit import compiled
from planner.model.reach import point_speed_bounds
from planner.model.robot import Robot


@compiled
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


def warm_up() -> None:
    """Load (or compile) the compiled bisection order, outside any timed call."""
    _end_then_bisection(3)


def bisection_order(n: int) -> np.ndarray:
    """Fractions k/n, k = 1..n-1, in bisection (breadth-first midpoint) order."""
    return _end_then_bisection(n)[1:]


class SegmentValidator:
    """Checks straight segments qa -> qb with at most `step` [m] of point motion per check.

    The end state first, then the interior in bisection order: one `is_valid` per state,
    or all of a segment's states in one call with `states_valid(qa, d, ts)` (True if
    every qa + t d, t in ts, is valid; `CollisionChecker.motion_states_valid`).
    """

    def __init__(
        self,
        robot: Robot,
        is_valid: Callable[[np.ndarray], bool],
        step: float,
        *,
        speed_bounds: np.ndarray | None = None,
        states_valid: Callable[[np.ndarray, np.ndarray, np.ndarray], bool] | None = None,
    ):
        if not step > 0:
            raise ValueError(f"step must be positive, got {step}")
        self.robot = robot
        self.is_valid = is_valid
        self.states_valid = states_valid
        self.step = float(step)
        self.r = point_speed_bounds(robot) if speed_bounds is None else speed_bounds
        self._diff = robot.space.difference

    def _count(self, d: np.ndarray) -> int:
        return max(1, int(np.ceil(float(self.r @ np.abs(d)) / self.step)))

    def states(self, qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
        """Interior states (n-1, dof) of the segment, in bisection order."""
        d = self._diff(qa, qb)
        return qa + bisection_order(self._count(d))[:, None] * d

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
        """
        if self.states_valid is not None:
            if deadline is not None and time.perf_counter() > deadline:
                return False
            d = self._diff(qa, qb)
            n = self._count(d)
            return self.states_valid(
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
    """Checks segments by their certificate (`MotionCertification.certify_motion`).

    The checker must offer certified motion; `rule` says when an interval of a segment is
    done (`CertificateRule`: with `tolerance` ~ 1e-4 m the segment is certified up to that
    motion; with the planning step it is a discrete check that skips clear stretches).
    """

    def __init__(self, robot: Robot, checker: MotionCertification, rule: CertificateRule):
        if not isinstance(checker, MotionCertification):
            raise TypeError(f"{type(checker).__name__} does not certify motion")
        self.robot = robot
        self.checker = checker
        self.rule = rule
        self.step = float(rule.tolerance)

    def certify(
        self, qa: np.ndarray, qb: np.ndarray, *, deadline: float | None = None
    ) -> MotionVerdict:
        """The certificate of qa -> qb (qa assumed valid)."""
        return self.checker.certify_motion(qa, qb, self.rule, deadline=deadline)

    def check(
        self,
        qa: np.ndarray,
        qb: np.ndarray,
        *,
        check_end: bool = True,
        deadline: float | None = None,
    ) -> bool:
        """True if the motion qa -> qb is certified free (qa assumed valid; qb is checked).

        Past `deadline` (a `time.perf_counter()` value) the check gives up and says False.
        """
        if deadline is not None and time.perf_counter() > deadline:
            return False
        return self.certify(qa, qb, deadline=deadline).certified


def path_length(robot: Robot, path: np.ndarray) -> float:
    """Sum of L2 joint-space segment lengths [rad] (continuous joints the short way)."""
    if len(path) < 2:
        return 0.0
    steps = robot.space.difference(path[:-1], path[1:])
    return float(np.linalg.norm(steps, axis=1).sum())


def interpolate_path(robot: Robot, path: np.ndarray, max_step: float) -> np.ndarray:
    """The path with every segment cut so that no joint-space step exceeds `max_step` (L2)."""
    space = robot.space
    out = [path[0]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        d = space.difference(a, b)
        n = max(1, int(np.ceil(np.linalg.norm(d) / max_step)))
        for k in range(1, n + 1):
            out.append(a + d * (k / n))
    return space.wrap(np.array(out))


__all__ = [
    "CertifiedSegmentValidator",
    "SegmentValidator",
    "bisection_order",
    "fill_end_then_bisection",
    "interpolate_path",
    "path_length",
    "warm_up",
]
