"""Joint-space planning: OMPL in the robot's configuration space, certified and simplified paths.

The pipeline (`planner.planning.pipeline`) in joint space:

1. check the start and a joint goal (or sample goal configurations for a pose goal);
2. solve with the chosen OMPL planner; motions are checked at `planning_step` [m] of
   robot point motion, in bisection order (RRT-Connect to a joint goal with the sphere
   hierarchy runs compiled instead: `planner.planning.rrt_connect`);
3. certify every segment of the path (`CertifiedSegmentValidator`, or discrete checks at
   `verify_step` without certificates); a segment that fails is re-planned lazily at
   half the step (only path segments pay the fine check, not the thousands of tree edges);
4. simplify (shortcuts and corner cutting), every new motion passing both checks.
"""

from __future__ import annotations

import time

import numpy as np

from planner.collision import CollisionChecker, HierarchicalChecker
from planner.errors import InvalidValue
from planner.planning import rrt_connect
from planner.planning.goal_sampling import GoalSampler, make_goal_sampler
from planner.planning.motion import (
    CertifiedSegmentValidator,
    SegmentValidator,
    expected_point_motion,
    pair_motion_weights,
    point_speed_bounds,
)
from planner.planning.ompl import (
    JointSpace,
    JointSpaceSetup,
    SampledGoalRegion,
    plan_segment,
    seed_ompl,
)
from planner.planning.pipeline import Run, check_state, splice
from planner.planning.planners import (
    POINT_MOTION_RANGE,
    PlannerSettings,
    RRTConnectSettings,
    planner_spec,
)
from planner.planning.problem import JointGoal, Problem
from planner.planning.result import GraphSize, PlanResult, PlanStatus
from planner.planning.settings import PlanSettings
from planner.planning.simplify import SimplifySettings, simplify_path


class _Checks:
    """The motion checks of one request: coarse while planning, fine (certified) for paths."""

    def __init__(self, problem: Problem, settings: PlanSettings, checker: CollisionChecker):
        robot = problem.robot
        m = settings.motion
        self.robot = robot
        self.checker = checker
        self.planning_step = m.resolved_planning_step(problem)
        self.speed_bounds = point_speed_bounds(robot)
        margins = hasattr(checker, "is_valid_with_margins")
        W = pair_motion_weights(robot, checker.pairs) if margins else None
        if margins and m.planning_margins:
            self.coarse = CertifiedSegmentValidator(
                robot, checker, W, self.planning_step, exact_margin=m.exact_margin
            )
        else:
            self.coarse = self.discrete(self.planning_step)
        # segment repairs run the compiled RRT-Connect too; on robots with continuous
        # joints they stay OMPL's (measured compiled on bounded joints only)
        self.compiled = bool(
            settings.compiled
            and isinstance(checker, HierarchicalChecker)
            and not robot.continuous.any()
        )
        self.exploration = settings.exploration  # of the compiled RRT-Connect
        self.certified = bool(margins and m.certify)
        if self.certified:
            self.fine = CertifiedSegmentValidator(
                robot, checker, W, m.certify_tolerance, exact_margin=m.exact_margin
            )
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
            motion_valid=getattr(self.checker, "motion_valid", None),
        )

    def failing(self, path: np.ndarray) -> list[int]:
        """Indices k of segments path[k] -> path[k+1] that fail the fine check."""
        return [k for k in range(len(path) - 1) if not self.fine.check(path[k], path[k + 1])]


def plan_joint_space(
    problem: Problem, settings: PlanSettings, checker: CollisionChecker
) -> PlanResult:
    """Plan a collision-free joint-space path (see the module docstring)."""
    robot = problem.robot
    check_state(problem, checker, problem.start, "start")
    sampler = None
    if isinstance(problem.goal, JointGoal):
        check_state(problem, checker, problem.goal.q, "goal")
    else:
        sampler = make_goal_sampler(problem, checker, settings.goal_sampling, seed=settings.seed)
    if planner_spec(settings.planner).informed and robot.continuous.any():
        names = [j.name for j in robot.joints if j.kind == "continuous"]
        raise InvalidValue(
            f"planner {settings.planner}",
            "uses informed sampling, which OMPL supports only without continuous joints "
            f"({', '.join(names)}); choose e.g. RRTstar or RRTConnect",
        )
    seed_ompl(settings.seed)  # before any OMPL object: space set-up draws a random projection
    checks = _Checks(problem, settings, checker)
    js = JointSpace(robot)
    reach = _compiled_reach(problem, settings, checker, checks)
    if checks.compiled:
        rrt_connect.warm_up(checker)  # outside the clock: loads the compiled planner
    if reach is not None:
        run = Run(problem, settings, checker, checks.planning_step, checks.verify_step)
        raw = _solve_compiled(run, checks, reach)
        if raw is None:
            return _unsolved(run, sampler)
    else:
        setup = JointSpaceSetup(js, checker.is_valid, checks.coarse)
        run = Run(problem, settings, checker, checks.planning_step, checks.verify_step)
        try:
            raw = _solve(setup, run, sampler)
            if raw is None:
                return _unsolved(run, sampler)
        finally:
            setup.close()
    if reach is None:
        verified, repaired = _certify(js, checks, run, raw)
    else:
        verified, repaired = _certify_or_replan(js, checks, run, raw, reach)
    run.planning_done()
    if verified is None:
        return run.result(
            PlanStatus.INVALID_PATH,
            raw_path=raw,
            repaired=repaired,
            message="the planner's path failed verification and could not be repaired in time",
        )
    path = verified
    if settings.simplify and len(path) > 2:
        with run.simplifying():
            path = simplify_path(
                robot,
                path,
                checks.coarse.check,
                checks.fine.check,
                seed=settings.seed,
                settings=SimplifySettings(time_limit=settings.simplify_time),
            )
    return run.result(PlanStatus.SOLVED, path=path, raw_path=verified, repaired=repaired)


def _solve(setup: JointSpaceSetup, run: Run, sampler: GoalSampler | None) -> np.ndarray | None:
    """Set start and goal, solve; the raw path (N, dof) with exact end points, or None."""
    problem, settings = run.problem, run.settings
    setup.set_start(problem.start)
    if sampler is None:
        setup.set_goal_configuration(problem.goal.q)
    else:
        sampler.initial(deadline=run.deadline)  # IK counts as planning time
        if not sampler.goals:
            return None
        region = SampledGoalRegion(
            setup.si, setup.js, sampler, setup.callbacks, period=sampler.settings.background_period
        )
        setup.set_goal(region)
        setup.callbacks.tick = region.tick
    setup.set_planner(settings.planner, settings.planner_settings or _default_settings(run))
    setup.setup()  # before anything can fail: some planners crash if destroyed un-setup
    setup.callbacks.exhausted = run.budget_spent()
    with run.solving():
        found = setup.solve(max(run.remaining(), 1e-3))
    run.graph = setup.graph_size()
    if not found:
        return None
    raw = setup.path()
    raw[0] = problem.start
    if sampler is None:
        raw[-1] = problem.goal.q
    else:
        reached = sampler.nearest_goal(raw[-1])
        if reached is not None and np.allclose(reached.q, raw[-1], atol=1e-9):
            raw[-1] = reached.q  # bit-exact goal configuration
        run.goal = sampler.report(raw[-1])
    return raw


def _compiled_reach(
    problem: Problem, settings: PlanSettings, checker: CollisionChecker, checks: _Checks
) -> float | None:
    """RRT-Connect's range [rad] if this request runs compiled (`rrt_connect`), else None.

    It does for RRT-Connect to a joint goal with the sphere hierarchy and discrete motion
    checks while planning (`PlanSettings.compiled`); the range is the one OMPL's planner
    would get (`_default_settings`, or the request's own; OMPL's default 0.2 x the
    space's extent for None, on a space without continuous joints).
    """
    if not (
        settings.compiled
        and settings.planner == "RRTConnect"
        and isinstance(problem.goal, JointGoal)
        and isinstance(checker, HierarchicalChecker)
        and isinstance(checks.coarse, SegmentValidator)
    ):
        return None
    ps = settings.planner_settings
    if ps is None:
        return _default_range(problem.robot)
    if type(ps) is not RRTConnectSettings:
        return None
    if ps.range is not None:
        return float(ps.range)
    robot = problem.robot
    if robot.continuous.any():
        return None
    return 0.2 * float(np.linalg.norm(robot.upper - robot.lower))


def _solve_compiled(run: Run, checks: _Checks, reach: float) -> np.ndarray | None:
    """The raw path (N, dof) by the compiled RRT-Connect, or None (time or budget spent)."""
    problem, settings = run.problem, run.settings
    budget = settings.check_budget
    with run.solving():
        sol = rrt_connect.solve(
            checks.checker,
            problem.start,
            problem.goal.q,
            speed_bounds=checks.speed_bounds,
            step=checks.planning_step,
            reach=reach,
            seed=settings.seed,
            deadline=run.deadline,
            budget=None if budget is None else budget - run.checks(),
            exploration=checks.exploration,
        )
    n = sol.start_tree + sol.goal_tree
    run.graph = GraphSize(n, n - 2)
    if sol.path is None:
        return None
    raw = sol.path
    raw[0], raw[-1] = problem.start, problem.goal.q
    return raw


def _default_range(robot) -> float:
    """RRT-Connect's default range [rad]: `POINT_MOTION_RANGE` of expected point motion."""
    return POINT_MOTION_RANGE / expected_point_motion(robot)


def _default_settings(run: Run) -> PlannerSettings | None:
    """RRT-Connect's range scaled to the robot's reach (`RRTConnectSettings`); else None."""
    if run.settings.planner != "RRTConnect":
        return None
    return RRTConnectSettings(range=_default_range(run.problem.robot))


def _unsolved(run: Run, sampler: GoalSampler | None) -> PlanResult:
    """The result when no path was found: no goal configuration at all, or a timeout."""
    limit = run.settings.time_limit
    if sampler is not None:
        run.goal = sampler.report(None)
        if not sampler.goals:
            st = sampler.stats
            if st.ik_solved and st.in_collision:
                pairs = ", ".join(f"{p} ({n}x)" for p, n in st.colliding_links.most_common(4))
                message = f"every IK solution found for the pose goal is in collision: {pairs}"
            else:
                message = (
                    f"no IK solution of the pose goal within {limit:g} s "
                    f"({st.attempts} attempts; closest {st.best_distance * 1e3:.1f} mm)"
                )
            return run.result(PlanStatus.NO_GOAL, message=message)
    spent = run.settings.check_budget is not None and run.checks() >= run.settings.check_budget
    within = f"{run.settings.check_budget} collision checks" if spent else f"{limit:g} s"
    return run.result(PlanStatus.TIMEOUT, message=f"no path found within {within}")


def _certify(
    js: JointSpace, checks: _Checks, run: Run, path: np.ndarray, deadline: float | None = None
) -> tuple[np.ndarray | None, int]:
    """The path with every segment certified; failing segments re-planned (lazily again).

    Repairs stop at `deadline` (default: the run's).
    """
    bad = checks.failing(path)
    if not bad:
        return path, 0
    deadline = run.deadline if deadline is None else deadline

    def replan(qa: np.ndarray, qb: np.ndarray) -> np.ndarray | None:
        return _repair_segment(js, checks, qa, qb, deadline, checks.planning_step / 2)

    return splice(path, bad, replan), len(bad)


def _certify_or_replan(
    js: JointSpace, checks: _Checks, run: Run, raw: np.ndarray, reach: float
) -> tuple[np.ndarray | None, int]:
    """`_certify` with half the time left; if its repairs fail, plan again at half the step.

    The default planning step is coarse (`MotionCheckSettings`): a tree edge can clip an
    obstacle between its checked states, in a pocket so narrow that no repair finds its
    way around. Then the whole problem is planned again, compiled, at half the step, with
    the time that is left.
    """
    verified, repaired = _certify(js, checks, run, raw, time.perf_counter() + run.remaining() / 2)
    if verified is not None or run.remaining() <= 0:
        return verified, repaired
    checks.planning_step /= 2
    run.planning_step = checks.planning_step
    again = _solve_compiled(run, checks, reach)
    if again is None:
        return None, repaired
    verified, more = _certify(js, checks, run, again)
    return verified, repaired + more


def _repair_segment(
    js: JointSpace, checks: _Checks, qa: np.ndarray, qb: np.ndarray, deadline: float, step: float
) -> np.ndarray | None:
    """A certified path qa -> qb, planned lazily: coarse checks at `step`, certify, recurse.

    Each level halves the planning step; below 5 mm the sub-planner checks its motions
    with the certificate itself. Certifying only the sub-path is what keeps this cheap.
    """
    final = step < 0.005
    if not final and checks.compiled:
        sub = _compiled_segment(checks, qa, qb, deadline, step)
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
    checks: _Checks, qa: np.ndarray, qb: np.ndarray, deadline: float, step: float
) -> np.ndarray | None:
    """`plan_segment` by the compiled RRT-Connect: qa -> qb at `step`.

    Its range is the segment's length (at least 0.05 rad): the detour around what the
    straight segment clips is usually near it, and extensions as long as OMPL's default
    (0.2 x the space's extent) wander off in a narrow passage.
    """
    robot = checks.robot
    length = float(np.linalg.norm(robot.difference(qa, qb)))
    sol = rrt_connect.solve(
        checks.checker,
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


__all__ = ["plan_joint_space"]
