"""A planning problem: robot, world, start configuration and goal."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeAlias

import numpy as np

from planner.constraints.base import Constraint
from planner.errors import InvalidValue
from planner.model.robot import Robot
from planner.planning.goals import GoalSet, PoseGoal, TaskGoal, TSRGoal
from planner.world.world import World


@dataclass(frozen=True)
class JointGoal:
    """Reach one configuration `q` (dof,)."""

    q: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "q", np.asarray(self.q, dtype=float).reshape(-1))


Goal: TypeAlias = JointGoal | PoseGoal | TSRGoal | GoalSet
GOAL_TYPES = (JointGoal, PoseGoal, TSRGoal, GoalSet)


@dataclass(frozen=True)
class Problem:
    """What to plan: the robot, its world, where it starts and where it must go.

    `goal` is a `JointGoal` (a configuration given as an array becomes one) or a task
    goal (`PoseGoal`, `TSRGoal`, `GoalSet`). `constraints` are task-space constraints the
    whole path must satisfy (none: plan in joint space). Values are checked and
    normalised once, here: the start and a joint goal within 1e-4 of a joint limit are
    clamped onto it (with a warning), anything else out of limits raises.
    """

    robot: Robot
    world: World
    start: np.ndarray
    goal: Goal
    name: str = ""
    constraints: tuple[Constraint, ...] = ()

    def __post_init__(self):
        robot = self.robot
        start = robot.space.as_configuration(self.start, "start")
        object.__setattr__(self, "start", robot.space.clamp_near_limits(start, "start"))
        goal: object = self.goal
        if isinstance(goal, np.ndarray | list | tuple):
            goal = JointGoal(np.asarray(goal, dtype=float))
        if isinstance(goal, JointGoal):
            q = robot.space.as_configuration(goal.q, "goal")
            goal = JointGoal(robot.space.clamp_near_limits(q, "goal"))
        elif not isinstance(goal, GOAL_TYPES):
            raise InvalidValue("goal", f"expected one of {_names(GOAL_TYPES)}, got {goal!r}")
        object.__setattr__(self, "goal", goal)
        constraints = tuple(self.constraints)
        for c in constraints:
            if not isinstance(c, Constraint):
                raise InvalidValue("constraints", f"not a task-space constraint: {c!r}")
        object.__setattr__(self, "constraints", constraints)


def _names(types: tuple[type, ...]) -> str:
    return ", ".join(t.__name__ for t in types)


__all__ = ["GOAL_TYPES", "Goal", "JointGoal", "Problem", "TaskGoal"]
