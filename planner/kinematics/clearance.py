"""The null-space clearance objective: obstacle distance of the moving links, and joint limits.

`planner.collision.distance.ClearanceQuery` measures every robot-obstacle pair on convex
hulls. Two changes make it fit a projection that runs thousands of times per plan: pairs
whose robot body no joint moves are left out (the Panda's base touches the table; that
distance is constant, has no gradient, and would always be the nearest), and a margin
query (one broad-phase call, ~15 us) first asks whether anything is within the influence
distance at all, so that the distance query (~110 us) runs only where it can matter.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from planner.collision.distance import Clearance, ClearanceQuery
from planner.kinematics.nullspace import (
    ClearanceObjective,
    JointLimitObjective,
    Objective,
    WeightedSum,
    limit_margin,
)
from planner.model.robot import Robot
from planner.world.world import World


class MovingClearanceQuery(ClearanceQuery):
    """`ClearanceQuery` over the robot bodies some joint moves, caching the last answer."""

    def __init__(self, robot: Robot, world: World):
        super().__init__(robot, world)
        geoms = robot.collision_model.geometryObjects
        n_robot = robot.collision_model.ngeoms
        self._pairs = [p for p in self._pairs if geoms[p.a].parentJoint > 0]
        self.geometry_model.removeAllCollisionPairs()
        for p in self._pairs:
            self.geometry_model.addCollisionPair(pin.CollisionPair(p.a, n_robot + p.b))
        self.geometry_data = pin.GeometryData(self.geometry_model)
        self._last_q = np.full(robot.dof, np.nan)
        self._last: Clearance | None = None
        self.queries = 0

    def nearest(self, q: np.ndarray) -> Clearance | None:
        """The closest moving pair at q (cached for repeated calls at one q)."""
        if not np.array_equal(q, self._last_q):
            self.queries += 1
            self._last = super().nearest(q)
            self._last_q[:] = q
        return self._last


class ClearanceField:
    """`w(q) = min(clearance, influence) + limit_weight * (Liegeois cost)`, and where it acts.

    `near(q)` is True if some moving link is within `influence` [m] of an obstacle
    (a margin query on the checker's hulls) or a joint is within `limit_fraction` of its
    range from a limit: elsewhere the null-space step has nothing to improve and is skipped.
    """

    def __init__(
        self,
        robot: Robot,
        world: World,
        checker,
        *,
        influence: float = 0.10,  # [m]
        limit_weight: float = 0.5,  # [m] per unit of the joint-range cost
        limit_fraction: float = 0.05,
    ):
        self.robot = robot
        self.query = MovingClearanceQuery(robot, world)
        self.influence = float(influence)
        self.limit_fraction = float(limit_fraction)
        terms: list[tuple[float, Objective]] = [
            (1.0, ClearanceObjective(robot, self.query, influence=influence))
        ]
        if limit_weight > 0:
            terms.append((float(limit_weight), JointLimitObjective(robot)))
        self.objective: Objective = WeightedSum(terms)
        self._checker = checker
        geoms = robot.collision_model.geometryObjects
        self._margins = np.array(
            [
                influence if p.b_is_obstacle and geoms[p.a].parentJoint > 0 else 0.0
                for p in checker.pairs
            ]
        )

    def __repr__(self) -> str:
        return f"ClearanceField(influence={self.influence:g}, pairs={self.query.pair_count})"

    def near(self, q: np.ndarray) -> bool:
        """True if an obstacle or a joint limit is close enough for the step to help."""
        if limit_margin(self.robot, q) < self.limit_fraction:
            return True
        return not self._checker.is_valid_with_margins(q, self._margins)

    def clearance(self, q: np.ndarray) -> float:
        """Hull distance [m] of the nearest moving link to an obstacle (inf without obstacles)."""
        c = self.query.nearest(q)
        return np.inf if c is None else c.distance


__all__ = ["ClearanceField", "MovingClearanceQuery"]
