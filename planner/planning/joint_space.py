"""Joint-space planning through OMPL's SimpleSetup, with verified and simplified paths.

The pipeline of `plan()`:

1. check the start and goal (limits, collisions: errors that name the joint or pair);
2. solve with the chosen OMPL planner; motions are checked at `planning_step` [m] of
   robot point motion, in bisection order;
3. verify every segment of the path at the finer `verify_step` [m]; a segment that
   fails is re-planned at that step (the lazy part: only path segments pay the fine
   check, not the thousands of tree edges);
4. simplify (shortcuts and B-spline smoothing) with every new motion checked at
   `verify_step`, then verify the final path once more.

Times: `planning_time` covers 1-3, `simplify_time` covers 4.
"""

from __future__ import annotations

import time

import numpy as np
import ompl.base as ob
import ompl.geometric as og

from planner.collision import CollisionChecker, make_checker
from planner.errors import InvalidValue, JointLimitViolation, PlannerFailure, StateInCollision
from planner.planning.motion import (
    CertifiedSegmentValidator,
    SegmentValidator,
    pair_motion_weights,
    path_length,
    point_speed_bounds,
)
from planner.planning.ompl_bridge import (
    Callbacks,
    JointSpace,
    MotionValidator,
    seed_ompl,
    validity_function,
)
from planner.planning.planners import allocate, planner_spec
from planner.planning.problem import JointGoal, Problem
from planner.planning.result import PlanResult, PlanStatus
from planner.planning.settings import PlanSettings
from planner.planning.simplify import SimplifySettings, simplify_path


def check_state(problem: Problem, checker: CollisionChecker, q: np.ndarray, what: str) -> None:
    """Raise if `q` is outside the joint limits or in collision (naming joint or pair)."""
    robot = problem.robot
    bad = robot.limit_violation(q)
    if bad is not None:
        j = robot.joints[bad[0]]
        raise JointLimitViolation(what, j.name, bad[1], j.lower, j.upper)
    if not checker.is_valid(q):
        raise StateInCollision(what, checker.colliding_pairs(q))


class _Context:
    """OMPL objects for one problem: space, SimpleSetup, validators."""

    def __init__(self, problem: Problem, settings: PlanSettings, checker: CollisionChecker):
        self.problem = problem
        self.robot = problem.robot
        self.checker = checker
        self.callbacks = Callbacks()
        self.js = JointSpace(self.robot)
        self.ss = og.SimpleSetup(self.js.space)
        self.si = self.ss.getSpaceInformation()
        self.ss.setStateValidityChecker(
            validity_function(self.js, checker.is_valid, self.callbacks)
        )
        r = point_speed_bounds(self.robot)
        m = settings.motion
        self.planning_step = m.resolved_planning_step(problem)
        margins = hasattr(checker, "is_valid_with_margins")
        W = pair_motion_weights(self.robot, checker.pairs) if margins else None
        if margins and m.planning_margins:
            self.coarse = CertifiedSegmentValidator(self.robot, checker, W, self.planning_step)
        else:
            self.coarse = SegmentValidator(
                self.robot, checker.is_valid, self.planning_step, speed_bounds=r
            )
        if margins and m.certify:
            self.fine = CertifiedSegmentValidator(self.robot, checker, W, m.certify_tolerance)
            self.verify_step = float(m.certify_tolerance)
        else:
            self.fine = SegmentValidator(
                self.robot, checker.is_valid, m.verify_step, speed_bounds=r
            )
            self.verify_step = float(m.verify_step)
        self.certified = bool(margins and m.certify)
        self.motion_validator = MotionValidator(self.si, self.js, self.coarse, self.callbacks)
        self.si.setMotionValidator(self.motion_validator)
        self.si.setup()

    def close(self) -> None:
        """Let go of the OMPL objects, and cut their links back to Python.

        Some planners keep their space information alive in reference cycles of their
        own (BIT* does); cutting the motion validator's links means such a leak holds a
        few OMPL objects, not the collision checker and its geometry. A traceback that
        outlives the call holds nothing heavy either.
        """
        if self.ss is not None:
            try:
                self.ss.clear()
            except RuntimeError:
                pass
        self.motion_validator.segments = None
        self.motion_validator._callbacks = None
        self.callbacks.ptc = None
        self.callbacks.tick = None
        self.motion_validator = self.ss = self.si = self.js = None


def plan(
    problem: Problem,
    settings: PlanSettings | None = None,
    *,
    checker: CollisionChecker | None = None,
) -> PlanResult:
    """Plan a collision-free joint-space path for `problem`.

    Raises `InputError` subclasses for bad input (start or goal outside limits or in
    collision); returns a `PlanResult` whose `status` says whether a path was found.
    """
    settings = settings or PlanSettings()
    robot = problem.robot
    if checker is None:
        checker = make_checker(
            robot, problem.world, settings.motion.backend, convex_hulls=settings.motion.convex_hulls
        )
    if problem.constraints:
        from planner.planning.constrained import plan_constrained  # task-space constraints

        return plan_constrained(problem, settings, checker=checker)
    start = problem.start
    check_state(problem, checker, start, "start")
    sampler = None
    if isinstance(problem.goal, JointGoal):
        check_state(problem, checker, problem.goal.q, "goal")
    else:
        from planner.planning.goal_sampling import make_goal_sampler  # pose goals

        sampler = make_goal_sampler(problem, checker, settings.goal_sampling, seed=settings.seed)

    spec = planner_spec(settings.planner)
    if spec.informed and robot.continuous.any():
        names = [j.name for j in robot.joints if j.kind == "continuous"]
        raise InvalidValue(
            f"planner {settings.planner}",
            "uses informed sampling, which OMPL supports only without continuous joints "
            f"({', '.join(names)}); choose e.g. RRTstar or RRTConnect",
        )
    seed_ompl(settings.seed)  # before any OMPL object: space set-up draws a random projection
    ctx = _Context(problem, settings, checker)
    try:
        return _plan_in_context(ctx, problem, settings, sampler)
    finally:
        ctx.close()


def _plan_in_context(
    ctx: _Context, problem: Problem, settings: PlanSettings, sampler
) -> PlanResult:
    """Solve, verify, simplify: the part of `plan()` that owns OMPL objects."""
    robot, checker, start = problem.robot, ctx.checker, problem.start
    t0 = time.perf_counter()  # pose goals: IK counts as planning time
    checks0 = checker.checks
    ctx.ss.setStartState(ctx.js.new_state(start))
    if sampler is None:
        ctx.ss.setGoalState(ctx.js.new_state(problem.goal.q))
    else:
        from planner.planning.ompl_bridge import SampledGoalRegion

        sampler.initial(deadline=t0 + settings.time_limit)
        if not sampler.goals:
            return _no_goal_result(ctx, sampler, settings, t0, checker.checks - checks0)
        region = SampledGoalRegion(
            ctx.si, ctx.js, sampler, ctx.callbacks, period=sampler.settings.background_period
        )
        ctx.ss.setGoal(region)
        ctx.callbacks.tick = region.tick
    planner = allocate(settings.planner, ctx.si, settings.planner_settings)
    ctx.ss.setPlanner(planner)
    try:
        ctx.ss.setup()  # before anything can fail: some planners crash if destroyed un-setup
    except RuntimeError as e:
        raise PlannerFailure(settings.planner, str(e)) from None

    t_solve = time.perf_counter()
    remaining = max(settings.time_limit - (t_solve - t0), 1e-3)
    ptc = ob.timedPlannerTerminationCondition(remaining)
    ctx.callbacks.ptc = ptc
    try:
        ctx.ss.solve(ptc)
    except RuntimeError as e:
        ctx.callbacks.raise_pending()  # an error of ours comes first
        raise PlannerFailure(settings.planner, str(e)) from None
    solve_time = time.perf_counter() - t_solve
    ctx.callbacks.tick = None
    ctx.callbacks.raise_pending()
    graph = ob.PlannerData(ctx.si)
    planner.getPlannerData(graph)
    graph_size = {"graph_states": graph.numVertices(), "graph_motions": graph.numEdges()}
    empty = np.zeros((0, robot.dof))
    common = dict(
        planner=settings.planner,
        joint_names=tuple(robot.joint_names),
        solve_time=solve_time,
        planning_step=ctx.planning_step,
        verify_step=ctx.verify_step,
        seed=settings.seed,
    )
    if not ctx.ss.haveExactSolutionPath():
        checks = checker.checks - checks0
        return PlanResult(
            PlanStatus.TIMEOUT,
            path=empty,
            raw_path=empty,
            planning_time=time.perf_counter() - t0,
            simplify_time=0.0,
            validity_checks=checks,
            planning_checks=checks,
            path_length=0.0,
            raw_path_length=0.0,
            message=f"no path found within {settings.time_limit:g} s",
            extras={**graph_size, **(sampler.report(None) if sampler is not None else {})},
            **common,
        )
    raw = ctx.js.path_to_array(ctx.ss.getSolutionPath())
    raw[0] = start
    if sampler is None:
        raw[-1] = problem.goal.q
    else:
        reached = sampler.nearest_goal(raw[-1])
        if reached is not None and np.allclose(reached.q, raw[-1], atol=1e-9):
            raw[-1] = reached.q  # bit-exact goal configuration
    extras = {**graph_size, **(sampler.report(raw[-1]) if sampler is not None else {})}
    verified, repaired = _verify_and_repair(ctx, raw, t0 + settings.time_limit, settings.seed)
    planning_time = time.perf_counter() - t0
    planning_checks = checker.checks - checks0
    if verified is None:
        return PlanResult(
            PlanStatus.INVALID_PATH,
            path=empty,
            raw_path=raw,
            planning_time=planning_time,
            simplify_time=0.0,
            validity_checks=planning_checks,
            planning_checks=planning_checks,
            path_length=0.0,
            raw_path_length=path_length(robot, raw),
            repaired_segments=repaired,
            message="the planner's path failed verification and could not be repaired in time",
            extras=extras,
            **common,
        )
    path = verified
    simplify_time = 0.0
    if settings.simplify and len(path) > 2:
        t1 = time.perf_counter()
        path = _simplify(ctx, path, settings)
        simplify_time = time.perf_counter() - t1
    return PlanResult(
        PlanStatus.SOLVED,
        path=path,
        raw_path=verified,
        planning_time=planning_time,
        simplify_time=simplify_time,
        validity_checks=checker.checks - checks0,
        planning_checks=planning_checks,
        path_length=path_length(robot, path),
        raw_path_length=path_length(robot, verified),
        repaired_segments=repaired,
        extras=extras,
        **common,
    )


def _no_goal_result(
    ctx: _Context, sampler, settings: PlanSettings, t0: float, checks: int
) -> PlanResult:
    """The result of a pose goal for which no collision-free IK solution was found in time."""
    st = sampler.stats
    if st.ik_solved and st.in_collision:
        pairs = ", ".join(f"{p} ({n}x)" for p, n in st.colliding_links.most_common(4))
        message = f"every IK solution found for the pose goal is in collision: {pairs}"
    else:
        message = (
            f"no IK solution of the pose goal within {settings.time_limit:g} s "
            f"({st.attempts} attempts; closest {st.best_distance * 1e3:.1f} mm)"
        )
    empty = np.zeros((0, ctx.robot.dof))
    return PlanResult(
        PlanStatus.NO_GOAL,
        planner=settings.planner,
        joint_names=tuple(ctx.robot.joint_names),
        path=empty,
        raw_path=empty,
        planning_time=time.perf_counter() - t0,
        simplify_time=0.0,
        solve_time=0.0,
        validity_checks=checks,
        planning_checks=checks,
        path_length=0.0,
        raw_path_length=0.0,
        planning_step=ctx.planning_step,
        verify_step=ctx.verify_step,
        seed=settings.seed,
        message=message,
        extras=sampler.report(None),
    )


def _failing_segments(ctx: _Context, path: np.ndarray) -> list[int]:
    """Indices k of segments path[k] -> path[k+1] that fail the fine check."""
    return [k for k in range(len(path) - 1) if not ctx.fine.check(path[k], path[k + 1])]


def _verify_and_repair(
    ctx: _Context, path: np.ndarray, deadline: float, seed: int
) -> tuple[np.ndarray | None, int]:
    """The path with every segment certified; failing segments re-planned (lazily again)."""
    bad = _failing_segments(ctx, path)
    if not bad:
        return path, 0
    pieces = []
    last = 0
    for k in bad:
        pieces.append(path[last : k + 1])
        sub = _repair_segment(ctx, path[k], path[k + 1], deadline, ctx.planning_step / 2)
        if sub is None:
            return None, len(bad)
        pieces.append(sub[1:-1])
        last = k + 1
    pieces.append(path[last:])
    return np.vstack(pieces), len(bad)


def _repair_segment(
    ctx: _Context, qa: np.ndarray, qb: np.ndarray, deadline: float, step: float
) -> np.ndarray | None:
    """A certified path qa -> qb, planned lazily: coarse checks at `step`, certify, recurse.

    Each level halves the planning step; below 5 mm the sub-planner checks its motions
    with the certificate itself. Certifying only the sub-path is what keeps this cheap.
    """
    final = step < 0.005
    validator = (
        ctx.fine
        if final
        else SegmentValidator(ctx.robot, ctx.checker.is_valid, step, speed_bounds=ctx.coarse.r)
    )
    sub = _plan_segment(ctx, qa, qb, validator, max(deadline - time.perf_counter(), 0.05))
    if sub is None:
        return None
    if final:
        return sub  # every motion of the sub-planner was certified
    out = [sub[0]]
    for a, b in zip(sub[:-1], sub[1:], strict=True):
        if ctx.fine.check(a, b):
            out.append(b)
            continue
        piece = _repair_segment(ctx, a, b, deadline, step / 2)
        if piece is None:
            return None
        out.extend(piece[1:])
    return np.array(out)


def _plan_segment(
    ctx: _Context, qa: np.ndarray, qb: np.ndarray, segments, time_limit: float
) -> np.ndarray | None:
    """A path qa -> qb by RRT-Connect with motions checked by `segments`."""
    ss = og.SimpleSetup(ctx.js.space)
    si = ss.getSpaceInformation()
    callbacks = Callbacks()
    ss.setStateValidityChecker(validity_function(ctx.js, ctx.checker.is_valid, callbacks))
    mv = MotionValidator(si, ctx.js, segments, callbacks)
    si.setMotionValidator(mv)
    si.setup()
    a, b = ctx.js.new_state(qa), ctx.js.new_state(qb)
    ss.setStartAndGoalStates(a, b)
    ss.setPlanner(og.RRTConnect(si))
    ptc = ob.timedPlannerTerminationCondition(time_limit)
    callbacks.ptc = ptc
    ss.solve(ptc)
    callbacks.raise_pending()
    if not ss.haveExactSolutionPath():
        return None
    sub = ctx.js.path_to_array(ss.getSolutionPath())
    sub[0], sub[-1] = qa, qb
    mv.segments = None  # cut the link back to the checker (see _Context.close)
    return sub


def _simplify(ctx: _Context, path: np.ndarray, settings: PlanSettings) -> np.ndarray:
    """Shortcut and smooth; every new segment passes the coarse and the fine (certified) check."""
    return simplify_path(
        ctx.robot,
        path,
        ctx.coarse.check,
        ctx.fine.check,
        seed=settings.seed,
        settings=SimplifySettings(time_limit=settings.simplify_time),
    )
