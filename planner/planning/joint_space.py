"""Joint-space planning: OMPL in the robot's configuration space, certified and simplified paths.

The pipeline (`planner.planning.pipeline`) in joint space:

1. check the start and a joint goal (or sample goal configurations for a pose goal);
2. solve with the chosen planner, by its runner in the registry (`planners`,
   `joint_runners`): OMPL's planners check their motions at `planning_step` [m] of robot
   point motion, in bisection order; RRT-Connect with the sphere hierarchy runs compiled
   next to the kernels (`planner.planning.rrt_connect`);
3. certify every segment of the path (`CertifiedSegmentValidator`, or discrete checks at
   `verify_step` without certificates); a segment that fails is re-planned lazily at
   half the step (only path segments pay the fine check, not the thousands of tree edges);
4. simplify (shortcuts and corner cutting), every new motion passing both checks;
   compiled next to the kernels where the checker's decisions are (`shortcut`).
"""

from __future__ import annotations

from planner.collision import CollisionChecker, CompiledDecisions
from planner.errors import InvalidValue
from planner.planning import rrt_connect
from planner.planning.goal_sampling import GoalSampler, make_goal_sampler
from planner.planning.joint_runners import MotionChecks, SolveJob
from planner.planning.ompl import JointSpace, seed_ompl
from planner.planning.pipeline import Run, check_state
from planner.planning.planners import planner_spec
from planner.planning.problem import JointGoal, Problem
from planner.planning.result import PlanResult, PlanStatus
from planner.planning.settings import PlanSettings
from planner.planning.simplify import CompiledChecks, SimplifySettings, simplify_path


def plan_joint_space(
    problem: Problem, settings: PlanSettings, checker: CollisionChecker
) -> PlanResult:
    """Plan a collision-free joint-space path (see the module docstring)."""
    robot = problem.robot
    spec = planner_spec(settings.planner)
    check_state(problem, checker, problem.start, "start")
    sampler = None
    if isinstance(problem.goal, JointGoal):
        check_state(problem, checker, problem.goal.q, "goal")
    else:
        sampler = make_goal_sampler(problem, checker, settings.goal_sampling, seed=settings.seed)
    if spec.informed and robot.space.continuous.any():
        names = [j.name for j in robot.joints if j.kind == "continuous"]
        raise InvalidValue(
            f"planner {settings.planner}",
            "uses informed sampling, which OMPL supports only without continuous joints "
            f"({', '.join(names)}); choose e.g. RRTstar or RRTConnect",
        )
    seed_ompl(settings.seed)  # before any OMPL object: space set-up draws a random projection
    planner_settings = spec.settings_for(robot, settings.planner_settings)
    checks = MotionChecks(problem, settings, checker, planner_settings)
    if isinstance(checker, CompiledDecisions):
        rrt_connect.warm_up(checker)  # outside the clock: loads the compiled planner
    compiled = CompiledChecks.of(checks) if settings.simplify else None
    if compiled is not None:
        compiled.warm_up()  # outside the clock, as the planner
    run = Run(
        problem, settings, checker, checks.planning_step, checks.verify_step, checks.certified
    )
    job = SolveJob(
        problem, settings, checker, checks, run, JointSpace(robot), sampler, planner_settings
    )
    raw = spec.runner.solve(job)
    if raw is None:
        return _unsolved(run, sampler)
    verified, repaired = spec.runner.certify(job, raw)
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
                compiled=compiled,
            )
    return run.result(PlanStatus.SOLVED, path=path, raw_path=verified, repaired=repaired)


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
                cap = sampler.settings.max_attempts
                spent_attempts = cap is not None and st.attempts >= cap
                within = f"{cap} IK attempts" if spent_attempts else f"{limit:g} s"
                message = (
                    f"no IK solution of the pose goal within {within} "
                    f"({st.attempts} attempts; closest {st.best_distance * 1e3:.1f} mm)"
                )
            return run.result(PlanStatus.NO_GOAL, message=message)
    spent = run.settings.check_budget is not None and run.checks() >= run.settings.check_budget
    within = f"{run.settings.check_budget} collision checks" if spent else f"{limit:g} s"
    return run.result(PlanStatus.TIMEOUT, message=f"no path found within {within}")


__all__ = ["plan_joint_space"]
