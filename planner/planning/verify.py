"""Independent re-check of a returned path: uniform joint-space steps, another backend.

This is the acceptance test of every path the planner returns: it does not share the
planner's motion validator (different discretisation, python-fcl's narrow phase by
default), so a path that passes here was not merely checked twice the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.collision import CollisionChecker, make_checker
from planner.model.robot import Robot
from planner.planning.motion import interpolate_path
from planner.world.world import World


@dataclass(frozen=True)
class PathCheck:
    """Outcome of a re-check: valid, states checked, first colliding state and its pairs."""

    valid: bool
    states_checked: int
    first_invalid: np.ndarray | None = None
    pairs: tuple[tuple[str, str], ...] = ()
    limit_violation: str = ""


def recheck_path(
    robot: Robot,
    world: World,
    path: np.ndarray,
    *,
    step: float = 0.005,
    checker: CollisionChecker | None = None,
    backend: str = "python-fcl",
) -> PathCheck:
    """Check every state of `path` interpolated at `step` [rad] (L2) for limits and collisions."""
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != robot.dof or len(path) == 0:
        return PathCheck(False, 0, limit_violation=f"path has shape {path.shape}")
    checker = checker or make_checker(robot, world, backend)
    states = interpolate_path(robot, path, step)
    for i, q in enumerate(states):
        bad = robot.limit_violation(q, tol=1e-7)
        if bad is not None:
            j = robot.joints[bad[0]]
            msg = f"joint '{j.name}' = {bad[1]:.6g} outside [{j.lower:.6g}, {j.upper:.6g}]"
            return PathCheck(False, i + 1, q, (), msg)
        if not checker.is_valid(q):
            return PathCheck(False, i + 1, q, tuple(checker.colliding_pairs(q)))
    return PathCheck(True, len(states))
