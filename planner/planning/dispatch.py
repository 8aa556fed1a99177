"""`plan()`: the one entry point that runs a problem through joint-space or constrained planning."""

from __future__ import annotations

from planner.collision import CollisionChecker
from planner.planning.constrained import plan_constrained
from planner.planning.joint_space import plan_joint_space
from planner.planning.problem import Problem
from planner.planning.result import PlanResult
from planner.planning.settings import PlanSettings


def plan(
    problem: Problem,
    settings: PlanSettings | None = None,
    *,
    checker: CollisionChecker | None = None,
) -> PlanResult:
    """Plan a collision-free path for `problem`; with constraints, on their manifold.

    Raises `InputError` subclasses for bad input (start or goal outside limits or in
    collision, off a constraint); returns a `PlanResult` whose `status` says whether a
    path was found. `checker` reuses a collision checker built for this robot and world.
    """
    settings = settings or PlanSettings()
    if checker is None:
        checker = settings.motion.checker(problem.robot, problem.world)
    if problem.constraints:
        return plan_constrained(problem, settings, checker)
    return plan_joint_space(problem, settings, checker)


__all__ = ["plan"]
