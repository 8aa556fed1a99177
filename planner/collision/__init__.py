"""Collision checking: one `CollisionChecker` interface, two FCL backends (coal, python-fcl)."""

from __future__ import annotations

from planner.collision.base import BodyPair, CollisionChecker, body_pairs
from planner.collision.coal_backend import CoalChecker, Proximity
from planner.collision.fcl_backend import FclChecker
from planner.errors import BackendNotFound
from planner.world.geometry import World
from planner.model.robot import Robot

BACKENDS = {"coal": CoalChecker, "python-fcl": FclChecker}


def make_checker(
    robot: Robot, world: World, backend: str = "coal", *, convex_hulls: bool = False
) -> CollisionChecker:
    """A collision checker of the named backend ('coal' or 'python-fcl')."""
    if backend not in BACKENDS:
        raise BackendNotFound(backend, BACKENDS)
    if backend == "coal":
        return CoalChecker(robot, world, convex_hulls=convex_hulls)
    return FclChecker(robot, world)


__all__ = [
    "BACKENDS",
    "BackendNotFound",
    "BodyPair",
    "CoalChecker",
    "CollisionChecker",
    "FclChecker",
    "Proximity",
    "body_pairs",
    "make_checker",
]
