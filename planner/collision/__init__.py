"""Collision checking: one contract of tiers (`base`), two FCL backends (coal, python-fcl)."""

from __future__ import annotations

from planner.collision.base import (
    Backend,
    BodyPair,
    CollisionChecker,
    CompiledDecisions,
    MotionCertification,
    PairClearance,
    body_pairs,
)
from planner.collision.certificate import CertificateRule, MotionVerdict
from planner.collision.coal_backend import CoalChecker
from planner.collision.fcl_backend import FclChecker
from planner.collision.hierarchy import HierarchicalChecker
from planner.errors import BackendNotFound
from planner.model.robot import Robot
from planner.world.world import World

BACKENDS = tuple(b.value for b in Backend)


def backend(name: str | Backend) -> Backend:
    """The backend of that name; raise `BackendNotFound` listing the known ones."""
    try:
        return Backend(name)
    except ValueError:
        raise BackendNotFound(str(name), BACKENDS) from None


def make_checker(
    robot: Robot,
    world: World,
    backend_name: str | Backend = Backend.COAL,
    *,
    convex_hulls: bool = False,
    hierarchy: bool = False,
) -> CollisionChecker:
    """A collision checker of the named backend ('coal' or 'python-fcl').

    With `hierarchy`, coal's exact check sits behind sphere covers that decide most
    states (`HierarchicalChecker`); the answers are the same.
    """
    if backend(backend_name) is Backend.COAL:
        if hierarchy:
            return HierarchicalChecker(robot, world, convex_hulls=convex_hulls)
        return CoalChecker(robot, world, convex_hulls=convex_hulls)
    return FclChecker(robot, world)


__all__ = [
    "BACKENDS",
    "Backend",
    "BackendNotFound",
    "BodyPair",
    "CertificateRule",
    "CoalChecker",
    "CollisionChecker",
    "CompiledDecisions",
    "FclChecker",
    "HierarchicalChecker",
    "MotionCertification",
    "MotionVerdict",
    "PairClearance",
    "backend",
    "body_pairs",
    "make_checker",
]
