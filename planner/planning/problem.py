"""A planning problem: robot, world, start configuration and goal."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.model.robot import Robot
from planner.world.world import World


@dataclass(frozen=True)
class JointGoal:
    """Reach one configuration `q` (dof,)."""

    q: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "q", np.asarray(self.q, dtype=float).reshape(-1))


@dataclass
class Problem:
    """What to plan: the robot, its world, where it starts and where it must go.

    `goal` is a `JointGoal`, or another goal type from `planner.planning.goals`.
    `constraints` (if any) are task-space constraints the whole path must satisfy.
    """

    robot: Robot
    world: World
    start: np.ndarray
    goal: Any
    name: str = ""
    constraints: tuple[Any, ...] = ()

    def __post_init__(self):
        robot = self.robot
        start = robot.as_configuration(self.start, "start")
        self.start = robot.clamp_near_limits(start, "start")
        if isinstance(self.goal, np.ndarray | list | tuple):
            self.goal = JointGoal(self.goal)
        if isinstance(self.goal, JointGoal):
            goal = robot.as_configuration(self.goal.q, "goal")
            self.goal = JointGoal(robot.clamp_near_limits(goal, "goal"))
        self.constraints = tuple(self.constraints)
