"""How the joint-space pipeline solves with a planner: the runners of the planner registry.

A runner (`planners.JointSpaceRunner`) takes a `SolveJob` (the request, its motion checks,
its clock) and returns the raw path, then certifies it segment by segment, re-planning
the segments that fail. Two runners cover the registry's planners:

- `OmplRunner`: OMPL's planner in the robot's configuration space, its motions checked
  through Python callbacks (`planner.planning.ompl`);
- `CompiledRRTConnect`: RRT-Connect compiled next to the collision kernels
  (`rrt_connect`), when the checker has compiled decisions; OMPL's otherwise.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import ompl.geometric as og

from planner.collision import (
    CertificateRule,
    CollisionChecker,
    CompiledDecisions,
    MotionCertification,
)
from planner.model.reach import expected_point_motion, point_speed_bounds
from planner.planning import motion, rrt_connect
from planner.planning.goal_sampling import GoalSampler
from planner.planning.motion import CertifiedSegmentValidator, SegmentValidator
from planner.planning.ompl import JointSpace, JointSpaceSetup, SampledGoalRegion, plan_segment
from planner.planning.pipeline import Run, splice
from planner.planning.planners import (
    POINT_MOTION_RANGE,
    Exploration,
    PlannerSettings,
    RRTConnectSettings,
)
from planner.planning.problem import JointGoal, Problem
from planner.planning.result import GraphSize
from planner.planning.settings import PlanSettings


class MotionChecks:
    """The motion checks of one request: coarse while planning, fine (certified) for paths.

    By the checker's tiers (`planner.collision.base`): with `MotionCertification`, paths
    are certified; without, checked at `verify_step`. With `CompiledDecisions`, segment
    repairs run the compiled RRT-Connect (unless the request's RRT-Connect settings say
    `compiled=False`).
    """

    def __init__(
        self,
        problem: Problem,
        settings: PlanSettings,
        checker: CollisionChecker,
        planner_settings: PlannerSettings,
    ):
        robot = problem.robot
        m = settings.motion
        motion.warm_up()  # outside the clock, as every compiled piece
        self.robot = robot
        self.checker = checker
        self.planning_step = m.resolved_planning_step(problem)
        self.speed_bounds = point_speed_bounds(robot)
        certifying = checker if isinstance(checker, MotionCertification) else None
        self.coarse: SegmentValidator | CertifiedSegmentValidator
        if certifying is not None and m.planning_margins:
            rule = CertificateRule(self.planning_step, exact_margin=m.exact_margin)
            self.coarse = CertifiedSegmentValidator(robot, certifying, rule)
        else:
            self.coarse = self.discrete(self.planning_step)
        rrt = (
            planner_settings
            if isinstance(planner_settings, RRTConnectSettings)
            else RRTConnectSettings()
        )
        # segment repairs run the compiled RRT-Connect too; on robots with continuous
        # joints they stay OMPL's (measured compiled on bounded joints only)
        self.compiled: CompiledDecisions | None = (
            checker
            if rrt.compiled
            and isinstance(checker, CompiledDecisions)
            and not robot.space.continuous.any()
            else None
        )
        self.exploration: Exploration = rrt.exploration  # of the compiled RRT-Connect
        self.certified = bool(certifying is not None and m.certify)
        self.fine: SegmentValidator | CertifiedSegmentValidator
        if certifying is not None and m.certify:
            self.fine = CertifiedSegmentValidator(robot, certifying, m.certificate_rule)
            self.verify_step = float(m.certify_tolerance)
        else:
            self.fine = self.discrete(m.verify_step)
            self.verify_step = float(m.verify_step)

    def discrete(self, step: float) -> SegmentValidator:
        """A discrete check at `step` [m] of point motion, in bisection order."""
        return SegmentValidator(
            self.robot,
            self.checker.is_valid,
            step,
            speed_bounds=self.speed_bounds,
            states_valid=self.checker.motion_states_valid,
        )

    def failing(self, path: np.ndarray) -> list[int]:
        """Indices k of segments path[k] -> path[k+1] that fail the fine check."""
        return [k for k in range(len(path) - 1) if not self.fine.check(path[k], path[k + 1])]


@dataclass
class SolveJob:
    """One joint-space request as a runner sees it.

    `sampler` samples a task goal's configurations (None for a joint goal);
    `planner_settings` are the request's or the planner's defaults for this robot.
    A runner may note how it solved (`reach`: the compiled RRT-Connect's range).
    """

    problem: Problem
    settings: PlanSettings
    checker: CollisionChecker
    checks: MotionChecks
    run: Run
    js: JointSpace
    sampler: GoalSampler | None
    planner_settings: PlannerSettings
    reach: float | None = None

    def goal_configuration(self) -> np.ndarray:
        """The joint goal's configuration (a job without a sampler has a joint goal)."""
        goal = self.problem.goal
        if not isinstance(goal, JointGoal):
            raise TypeError(f"a {type(goal).__name__} is reached through a goal sampler")
        return goal.q


# -- certification, shared by the runners ------------------------------------------------


def certify_segments(
    job: SolveJob, path: np.ndarray, deadline: float | None = None
) -> tuple[np.ndarray | None, int]:
    """The path with every segment certified; failing segments re-planned (lazily again).

    Repairs stop at `deadline` (default: the run's).
    """
    checks = job.checks
    bad = checks.failing(path)
    if not bad:
        return path, 0
    deadline = job.run.deadline if deadline is None else deadline

    def replan(qa: np.ndarray, qb: np.ndarray) -> np.ndarray | None:
        return _repair_segment(job.js, checks, qa, qb, deadline, checks.planning_step / 2)

    return splice(path, bad, replan), len(bad)


def _repair_segment(
    js: JointSpace,
    checks: MotionChecks,
    qa: np.ndarray,
    qb: np.ndarray,
    deadline: float,
    step: float,
) -> np.ndarray | None:
    """A certified path qa -> qb, planned lazily: coarse checks at `step`, certify, recurse.

    Each level halves the planning step; below 5 mm the sub-planner checks its motions
    with the certificate itself. Certifying only the sub-path is what keeps this cheap.
    """
    final = step < 0.005
    if not final and checks.compiled is not None:
        sub = _compiled_segment(checks, checks.compiled, qa, qb, deadline, step)
    else:
        validator = checks.fine if final else checks.discrete(step)
        limit = max(deadline - time.perf_counter(), 0.05)
        sub = plan_segment(js, checks.checker.is_valid, validator, qa, qb, limit)
    if sub is None:
        return None
    if final:
        return sub  # every motion of the sub-planner was certified
    out = [sub[0]]
    for a, b in zip(sub[:-1], sub[1:], strict=True):
        if checks.fine.check(a, b):
            out.append(b)
            continue
        piece = _repair_segment(js, checks, a, b, deadline, step / 2)
        if piece is None:
            return None
        out.extend(piece[1:])
    return np.array(out)


def _compiled_segment(
    checks: MotionChecks,
    compiled: CompiledDecisions,
    qa: np.ndarray,
    qb: np.ndarray,
    deadline: float,
    step: float,
) -> np.ndarray | None:
    """`plan_segment` by the compiled RRT-Connect: qa -> qb at `step`.

    Its range is the segment's length (at least 0.05 rad): the detour around what the
    straight segment clips is usually near it, and extensions as long as OMPL's default
    (0.2 x the space's extent) wander off in a narrow passage.
    """
    length = float(np.linalg.norm(checks.robot.space.difference(qa, qb)))
    sol = rrt_connect.solve(
        compiled,
        qa,
        qb,
        speed_bounds=checks.speed_bounds,
        step=step,
        reach=max(length, 0.05),
        seed=0,
        deadline=max(deadline, time.perf_counter() + 0.05),
        exploration=checks.exploration,
    )
    if sol.path is None:
        return None
    sub = sol.path
    sub[0], sub[-1] = qa, qb
    return sub


# -- OMPL's planners -----------------------------------------------------------------------


class OmplRunner:
    """OMPL's planner `ompl_class` in the robot's configuration space (Python callbacks)."""

    def __init__(self, ompl_class: Any):
        self.ompl_class = ompl_class

    def __repr__(self) -> str:
        return f"OmplRunner({self.ompl_class.__name__})"

    def solve(self, job: SolveJob) -> np.ndarray | None:
        """Set start and goal, solve; the raw path (N, dof) with exact end points, or None."""
        run, sampler, problem = job.run, job.sampler, job.problem
        setup = JointSpaceSetup(job.js, job.checker.is_valid, job.checks.coarse)
        try:
            setup.set_start(problem.start)
            if sampler is None:
                setup.set_goal_configuration(job.goal_configuration())
            else:
                sampler.initial(deadline=run.deadline)  # IK counts as planning time
                if not sampler.goals:
                    return None
                region = SampledGoalRegion(
                    setup.si,
                    job.js,
                    sampler,
                    setup.callbacks,
                    period=sampler.settings.background_period,
                )
                setup.set_goal(region)
                setup.callbacks.tick = region.tick
            setup.set_planner(job.settings.planner, job.planner_settings)
            setup.setup()  # before anything can fail: some planners crash if destroyed un-setup
            setup.callbacks.exhausted = run.budget_spent()
            with run.solving():
                found = setup.solve(max(run.remaining(), 1e-3))
            run.graph = setup.graph_size()
            if not found:
                return None
            raw = setup.path()
        finally:
            setup.close()
        raw[0] = problem.start
        if sampler is None:
            raw[-1] = job.goal_configuration()
        else:
            reached = sampler.nearest_goal(raw[-1])
            if reached is not None and np.allclose(reached.q, raw[-1], atol=1e-9):
                raw[-1] = reached.q  # bit-exact goal configuration
            run.goal = sampler.report(raw[-1])
        return raw

    def certify(self, job: SolveJob, raw: np.ndarray) -> tuple[np.ndarray | None, int]:
        """Every segment certified, the failing ones re-planned (`certify_segments`)."""
        return certify_segments(job, raw)


# -- RRT-Connect, compiled ----------------------------------------------------------------


def default_range(robot) -> float:
    """RRT-Connect's default range [rad]: `POINT_MOTION_RANGE` of expected point motion."""
    return POINT_MOTION_RANGE / expected_point_motion(robot)


def rrt_connect_defaults(robot) -> RRTConnectSettings:
    """RRT-Connect's settings with the range scaled to the robot's reach (`default_range`)."""
    return RRTConnectSettings(range=default_range(robot))


class CompiledRRTConnect:
    """RRT-Connect compiled next to the kernels (`rrt_connect`), or OMPL's where it cannot.

    It runs compiled with a checker that has compiled decisions (the sphere hierarchy),
    discrete motion checks while planning and `RRTConnectSettings.compiled`, to a joint
    goal or to the sampled configurations of a task goal (`_solve_sampled`); its range is
    the one OMPL's planner would get (OMPL's default 0.2 x the space's extent for a range
    of None, on a space without continuous joints). Otherwise OMPL's RRT-Connect.
    """

    def __init__(self):
        self.ompl = OmplRunner(og.RRTConnect)

    def __repr__(self) -> str:
        return "CompiledRRTConnect()"

    def _reach(self, job: SolveJob) -> float | None:
        ps = job.planner_settings
        if not (
            isinstance(ps, RRTConnectSettings)
            and ps.compiled
            and isinstance(job.checker, CompiledDecisions)
            and isinstance(job.checks.coarse, SegmentValidator)
        ):
            return None
        if ps.range is not None:
            return float(ps.range)
        robot = job.problem.robot
        if robot.space.continuous.any():
            return None
        return 0.2 * float(np.linalg.norm(robot.space.upper - robot.space.lower))

    def solve(self, job: SolveJob) -> np.ndarray | None:
        """The raw path, compiled where the request allows (else OMPL's RRT-Connect)."""
        job.reach = self._reach(job)
        if job.reach is None:
            return self.ompl.solve(job)
        if job.sampler is None:
            return _solve_compiled(job, job.reach, job.goal_configuration()[None])
        return _solve_sampled(job, job.reach, job.sampler)

    def certify(self, job: SolveJob, raw: np.ndarray) -> tuple[np.ndarray | None, int]:
        """`certify_segments`; after a compiled run, with half the time left, then re-planned.

        The default planning step is coarse (`MotionCheckSettings`): a tree edge can clip
        an obstacle between its checked states, in a pocket so narrow that no repair finds
        its way around. If the repairs fail, the whole problem is planned again,
        compiled, at half the step, with the time that is left.
        """
        if job.reach is None:
            return certify_segments(job, raw)
        run, checks = job.run, job.checks
        half = time.perf_counter() + run.remaining() / 2
        verified, repaired = certify_segments(job, raw, half)
        if verified is not None or run.remaining() <= 0:
            return verified, repaired
        checks.planning_step /= 2
        run.planning_step = checks.planning_step
        again = _solve_compiled(job, job.reach, raw[-1:])  # the goal the path reached
        if again is None:
            return None, repaired
        verified, more = certify_segments(job, again)
        return verified, repaired + more


def _solve_compiled(
    job: SolveJob,
    reach: float,
    goals: np.ndarray,
    *,
    budget: int | None = None,
    seed: int | None = None,
) -> np.ndarray | None:
    """The raw path (N, dof) by the compiled RRT-Connect to any of `goals` (G, dof), or None.

    None when the time, the request's check budget or `budget` (checks of this call) is
    spent. The path ends bit-exactly on the goal it reaches.
    """
    run, settings, problem, checks = job.run, job.settings, job.problem, job.checks
    left = None if settings.check_budget is None else settings.check_budget - run.checks()
    if budget is not None:
        left = budget if left is None else min(left, budget)
    checker = job.checker
    assert isinstance(checker, CompiledDecisions)  # `CompiledRRTConnect._reach` chose it
    with run.solving():
        sol = rrt_connect.solve(
            checker,
            problem.start,
            goals,
            speed_bounds=checks.speed_bounds,
            step=checks.planning_step,
            reach=reach,
            seed=settings.seed if seed is None else seed,
            deadline=run.deadline,
            budget=left,
            exploration=checks.exploration,
        )
    n = sol.start_tree + sol.goal_tree
    run.graph = GraphSize(n, n - 1 - len(goals))
    if sol.path is None:
        return None
    raw = sol.path
    raw[0] = problem.start
    return raw


def _solve_sampled(job: SolveJob, reach: float, sampler: GoalSampler) -> np.ndarray | None:
    """The compiled RRT-Connect to a task goal's sampled configurations, restarted as needed.

    The sampler's first goals go in at once, as roots of the goal tree, the cheapest to
    reach first (`order_goals`). A run that ends without a path (after `run_checks`
    checks, doubling each time) samples `restart_attempts` more goals and plans again,
    from new trees, with all of them: restarts with a doubling budget suit the
    heavy-tailed run times of RRT-Connect (Luby, Sinclair and Zuckerman 1993), and cost at
    most as much again as the last run. Runs end on check counts, not on the clock: a
    seed gives the same goals and the same path.
    """
    run, settings, problem = job.run, job.settings, job.problem
    s = sampler.settings
    sampler.initial(deadline=run.deadline)  # IK counts as planning time
    if not sampler.goals:
        return None
    run_checks = s.run_checks
    for k in range(1 << 30):
        goals = order_goals(
            problem.robot, problem.start, [g.q for g in sampler.goals], job.checks.speed_bounds
        )
        raw = _solve_compiled(job, reach, goals, budget=run_checks, seed=settings.seed + k)
        if raw is not None:
            run.goal = sampler.report(raw[-1])
            return raw
        spent = settings.check_budget is not None and run.checks() >= settings.check_budget
        if spent or run.remaining() <= 0:
            return None
        for _ in range(s.restart_attempts):
            if sampler.enough():
                break
            sampler.attempt()
        run_checks *= 2
    return None


def order_goals(
    robot, start: np.ndarray, goals: list[np.ndarray], speed_bounds: np.ndarray
) -> np.ndarray:
    """Goal configurations (G, dof), the cheapest to reach first: the least point motion.

    `speed_bounds @ |q - start|` bounds how far any robot point moves on the straight
    motion, which is what the checks of that motion (at a fixed step of point motion)
    scale with.
    """
    G = np.array(goals, dtype=float)
    cost = np.abs(robot.space.difference(start[None, :], G)) @ speed_bounds
    return G[np.argsort(cost, kind="stable")]


__all__ = [
    "CompiledRRTConnect",
    "MotionChecks",
    "OmplRunner",
    "SolveJob",
    "certify_segments",
    "default_range",
    "order_goals",
    "rrt_connect_defaults",
]
