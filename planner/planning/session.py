"""A planning session: one robot in one world, many queries (MoveIt keeps a planning scene).

`plan()` builds a collision checker per call: its sphere covers come from a cache and
its compiled kernels from disk, but the checker itself (coal's geometry, the obstacle
table, the pair weights) is built each time, a few to tens of milliseconds. A session
builds the checker once, for every query in its world; moving, adding or removing an
obstacle rebuilds it, once, on the next query.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from planner.collision import CertificateRule, CollisionChecker, MotionCertification
from planner.constraints.base import Constraint
from planner.errors import InvalidValue
from planner.model.robot import Robot
from planner.planning.dispatch import plan
from planner.planning.problem import Goal, JointGoal, Problem
from planner.planning.result import PlanResult
from planner.planning.settings import MotionCheckSettings, PlanSettings
from planner.planning.verify import PathCertificate, certify_path
from planner.world.world import Obstacle, World


class PlanningSession:
    """Plan many times for `robot` in `world`; the collision checker is built once per world.

    `settings` are the queries' defaults; a query may pass its own. The checker follows
    the settings' motion checks (backend, hierarchy, convex hulls), as `plan()` builds it:
    one checker per kind of motion checks the queries ask for.
    """

    def __init__(
        self, robot: Robot, world: World | None = None, settings: PlanSettings | None = None
    ):
        self.robot = robot
        self.settings = settings or PlanSettings()
        self._world = world or World()
        self._checkers: dict[tuple, CollisionChecker] = {}

    @classmethod
    def of(cls, problem: Problem, settings: PlanSettings | None = None) -> PlanningSession:
        """A session in `problem`'s world, for its robot."""
        return cls(problem.robot, problem.world, settings)

    def __repr__(self) -> str:
        return (
            f"PlanningSession(robot={self.robot.name!r}, "
            f"obstacles={len(self._world.obstacles)}, checkers={len(self._checkers)})"
        )

    @property
    def world(self) -> World:
        """The session's world as it is now."""
        return self._world

    def checker(self, motion: MotionCheckSettings | None = None) -> CollisionChecker:
        """The session's checker for these motion checks (default: the session's), built once."""
        m = motion or self.settings.motion
        key = (m.backend, m.convex_hulls, m.hierarchy)
        if key not in self._checkers:
            self._checkers[key] = m.checker(self.robot, self._world)
        return self._checkers[key]

    # -- the world -----------------------------------------------------------------------

    def set_world(self, world: World) -> None:
        """Replace the world; the checkers are rebuilt on the next query."""
        self._world = world
        self._checkers.clear()

    def move_obstacle(self, name: str, pose: np.ndarray) -> None:
        """Move obstacle `name` to `pose` (4, 4), T_world_shape."""
        self.set_world(self._world.with_pose(name, pose))

    def add_obstacle(self, obstacle: Obstacle) -> None:
        """Add `obstacle` (or replace the obstacle of its name)."""
        self.set_world(self._world.with_obstacle(obstacle))

    def remove_obstacle(self, name: str) -> None:
        """Remove obstacle `name`."""
        self.set_world(self._world.without(name))

    # -- queries -------------------------------------------------------------------------

    def plan(
        self,
        start: np.ndarray,
        goal: Goal | np.ndarray,
        *,
        constraints: Sequence[Constraint] = (),
        settings: PlanSettings | None = None,
        name: str = "",
    ) -> PlanResult:
        """`plan()` from `start` to `goal` in the session's world, with the session's checker."""
        settings = settings or self.settings
        if isinstance(goal, np.ndarray):
            goal = JointGoal(goal)
        problem = Problem(
            self.robot, self._world, start, goal, name=name, constraints=tuple(constraints)
        )
        return plan(problem, settings, checker=self.checker(settings.motion))

    def plan_problem(self, problem: Problem, settings: PlanSettings | None = None) -> PlanResult:
        """`plan()` of a problem of this robot and world, with the session's checker."""
        if problem.robot is not self.robot or problem.world is not self._world:
            raise InvalidValue(
                "problem", "belongs to another robot or world than the session's: use its own"
            )
        settings = settings or self.settings
        return plan(problem, settings, checker=self.checker(settings.motion))

    def verify(self, path: np.ndarray, rule: CertificateRule | None = None) -> PathCertificate:
        """The certificate of `path` (N, dof) in the session's world (`certify_path`)."""
        m = self.settings.motion
        checker = self.checker()
        if not isinstance(checker, MotionCertification):
            raise InvalidValue(
                "collision backend", f"{checker.backend} does not certify motion: use coal"
            )
        rule = rule or m.certificate_rule
        return certify_path(self.robot, np.asarray(path, dtype=float), checker, rule)


__all__ = ["PlanningSession"]
