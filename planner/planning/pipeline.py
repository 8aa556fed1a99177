"""The planning pipeline shared by joint-space and constrained planning.

Both planners go through the same steps and build their results the same way:

1. check the start and the goal (`check_state`: limits and collisions, errors that name
   the joint or the pair);
2. solve with an OMPL planner (`planner.planning.ompl`), timed by a `Run`;
3. certify the path segment by segment and re-plan the segments that fail (`splice`);
4. shorten it (`shortcut`), every new piece checked like the rest;
5. build the `PlanResult` (`Run.result`): `planning_time` covers 1-3 (goal sampling
   included), `simplify_time` covers 4.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from planner.collision import CollisionChecker
from planner.errors import JointLimitViolation, StateInCollision
from planner.planning.motion import path_length
from planner.planning.problem import Problem
from planner.planning.result import (
    ConstrainedReport,
    GoalReport,
    GraphSize,
    PlanResult,
    PlanStatus,
)
from planner.planning.settings import PlanSettings


def check_state(problem: Problem, checker: CollisionChecker, q: np.ndarray, what: str) -> None:
    """Raise if `q` is outside the joint limits or in collision (naming joint or pair)."""
    robot = problem.robot
    bad = robot.space.limit_violation(q)
    if bad is not None:
        j = robot.joints[bad[0]]
        raise JointLimitViolation(what, j.name, bad[1], j.lower, j.upper)
    if not checker.is_valid(q):
        raise StateInCollision(what, checker.colliding_pairs(q))


@dataclass
class Run:
    """One planning request in progress: its clock, its check count, and what it reports."""

    problem: Problem
    settings: PlanSettings
    checker: CollisionChecker
    planning_step: float  # [m]
    verify_step: float  # [m]
    certified: bool  # segments are certified (else checked at `verify_step`)
    t0: float = field(default_factory=time.perf_counter)
    checks0: int = 0
    solve_time: float = 0.0  # [s] inside OMPL's solve()
    simplify_time: float = 0.0  # [s]
    planning_time: float | None = None  # [s] set by `planning_done`
    planning_checks: int | None = None
    graph: GraphSize = field(default_factory=GraphSize)
    goal: GoalReport | None = None
    constrained: ConstrainedReport | None = None

    def __post_init__(self):
        self.checks0 = self.checker.checks

    @property
    def deadline(self) -> float:
        """`time.perf_counter()` value at which the planning time limit is over."""
        return self.t0 + self.settings.time_limit

    def remaining(self) -> float:
        """Seconds left of the planning time limit (may be negative)."""
        return self.deadline - time.perf_counter()

    def checks(self) -> int:
        """Collision checks so far in this request."""
        return self.checker.checks - self.checks0

    def budget_spent(self):
        """A `Callbacks.exhausted` test for the settings' `check_budget` (None without one)."""
        budget = self.settings.check_budget
        if budget is None:
            return None
        checker, limit = self.checker, self.checker.checks + budget
        return lambda: checker.checks >= limit

    @contextmanager
    def solving(self):
        """Time a block as OMPL solve time."""
        t = time.perf_counter()
        try:
            yield
        finally:
            self.solve_time += time.perf_counter() - t

    @contextmanager
    def simplifying(self):
        """Time a block as simplification (not counted in `planning_time`)."""
        t = time.perf_counter()
        try:
            yield
        finally:
            self.simplify_time += time.perf_counter() - t

    def planning_done(self) -> None:
        """Planning (solve, certification, repair) is over: freeze its time and checks."""
        self.planning_time = time.perf_counter() - self.t0 - self.simplify_time
        self.planning_checks = self.checks()

    def result(
        self,
        status: PlanStatus,
        *,
        path: np.ndarray | None = None,
        raw_path: np.ndarray | None = None,
        repaired: int = 0,
        message: str = "",
    ) -> PlanResult:
        """The typed result of this request (`planning_done` is implied if not yet called)."""
        if self.planning_time is None:
            self.planning_done()
        planning_time, planning_checks = self.planning_time, self.planning_checks
        assert planning_time is not None and planning_checks is not None  # by `planning_done`
        robot = self.problem.robot
        empty = np.zeros((0, robot.dof))
        path = empty if path is None else path
        raw = empty if raw_path is None else raw_path
        return PlanResult(
            status,
            planner=self.settings.planner,
            joint_names=tuple(robot.joint_names),
            path=path,
            raw_path=raw,
            planning_time=float(planning_time),
            simplify_time=self.simplify_time,
            solve_time=self.solve_time,
            validity_checks=self.checks(),
            planning_checks=int(planning_checks),
            path_length=path_length(robot, path),
            raw_path_length=path_length(robot, raw),
            planning_step=self.planning_step,
            verify_step=self.verify_step,
            repaired_segments=repaired,
            seed=self.settings.seed,
            certified=self.certified and status is PlanStatus.SOLVED,
            message=message,
            graph=self.graph,
            goal=self.goal,
            constrained=self.constrained,
        )


def splice(
    path: np.ndarray,
    bad: Sequence[int],
    replan: Callable[[np.ndarray, np.ndarray], np.ndarray | None],
    *,
    window: int = 0,
    valid: Callable[[np.ndarray], bool] | None = None,
) -> np.ndarray | None:
    """`path` (N, d) with each failing segment k (path[k] -> path[k+1]) re-planned.

    The piece replaced spans `window` states either side of the segment, widened until
    its ends pass `valid` (states that were never checked on their own, such as geodesic
    states, must not become the ends of a re-planned piece). `replan(a, b)` returns a
    path from a to b (its ends included) or None; a None makes the whole splice None.
    """
    pieces = []
    last = 0
    n = len(path)
    for k in sorted(set(bad)):
        if k < last:
            continue  # inside the window of the previous repair
        a, b = max(last, k - window), min(n - 1, k + 1 + window)
        if valid is not None:
            while a > last and not valid(path[a]):
                a -= 1
            while b < n - 1 and not valid(path[b]):
                b += 1
        pieces.append(path[last : a + 1])
        sub = replan(path[a], path[b])
        if sub is None:
            return None
        pieces.append(sub[1:-1])
        last = b
    pieces.append(path[last:])
    return np.vstack(pieces)


@dataclass(frozen=True)
class ShortcutChoice:
    """A candidate shortcut: replace the path between p1 (on or at k1) and p2 (on or at k2).

    The new path is `path[: k1 + 1] + connect(p1, p2) + path[k2 + 1 :]`; `old` is the
    length of the path between p1 and p2 that the shortcut would replace.
    """

    k1: int
    p1: np.ndarray
    k2: int
    p2: np.ndarray
    old: float


def shortcut(
    path: list[np.ndarray],
    *,
    attempts: int,
    rng: np.random.Generator,
    pick: Callable[[list[np.ndarray], np.random.Generator], ShortcutChoice | None],
    connect: Callable[[np.ndarray, np.ndarray], list[np.ndarray] | None],
    length: Callable[[Sequence[np.ndarray]], float],
    expired: Callable[[], bool],
    eps: float = 1e-9,
) -> list[np.ndarray]:
    """Random shortcuts: `attempts` times, pick two points and join them if that is shorter.

    `connect(p1, p2)` returns the checked states from p1 to p2 (both included) or None.
    The chord is tried only if it is shorter than what it replaces, and the connection
    is kept only if it is (by more than `eps`).
    """
    for _ in range(attempts):
        if expired() or len(path) < 3:
            break
        c = pick(path, rng)
        if c is None or length([c.p1, c.p2]) >= c.old - eps:
            continue
        seg = connect(c.p1, c.p2)
        if seg is None or length(seg) >= c.old - eps:
            continue
        path = path[: c.k1 + 1] + list(seg) + path[c.k2 + 1 :]
        path = [q for i, q in enumerate(path) if i == 0 or np.linalg.norm(q - path[i - 1]) > 1e-9]
    return path


__all__ = ["Run", "ShortcutChoice", "check_state", "shortcut", "splice"]
