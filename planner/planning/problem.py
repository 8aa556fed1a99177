"""A planning problem: robot, world, start configuration and goal."""

from __future__ import annotations

from dataclasses import dataclass, field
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
    constraints: list[Any] = field(default_factory=list)

    def __post_init__(self):
        self.start = self.robot.as_configuration(self.start, "start")
        if isinstance(self.goal, np.ndarray | list | tuple):
            self.goal = JointGoal(self.goal)
        if isinstance(self.goal, JointGoal):
            self.goal = JointGoal(self.robot.as_configuration(self.goal.q, "goal"))
