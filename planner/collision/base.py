"""The collision checker interface and the pairs of bodies it must test."""

from __future__ import annotations

import enum
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from planner.model.robot import Robot
from planner.world.world import World


class Backend(enum.StrEnum):
    """The collision backends: coal (default, fast) and python-fcl (second, independent)."""

    COAL = "coal"
    PYTHON_FCL = "python-fcl"


@dataclass(frozen=True)
class BodyPair:
    """Two bodies to test: robot geometry `a` against robot geometry or obstacle `b`."""

    a: int  # index into robot.collision_model.geometryObjects
    b: int  # robot geometry index, or obstacle index when `b_is_obstacle`
    b_is_obstacle: bool
    names: tuple[str, str]  # (link, link or obstacle) names


def body_pairs(robot: Robot, world: World) -> list[BodyPair]:
    """Every pair that can collide and is not allowed to.

    Self pairs skip geometries on one rigid body (same Pinocchio joint: their relative
    pose never changes), the SRDF's disabled pairs and the world's allowed pairs.
    A robot without an SRDF also skips bodies joined by one joint (MoveIt's "Adjacent"
    pairs, which its setup assistant disables): without it, most URDFs collide with
    themselves at every configuration. Robot-obstacle pairs skip the allowed pairs.

    An attached body (`robot.attached_geometry`) is checked against every robot geometry
    but those its derived robot disables (its own link and its touch links), whatever
    joint carries them: a grasped box can hit the wrist that holds it. Two attached
    bodies on one rigid body are not checked against each other.
    """
    gm = robot.collision_model
    geoms = gm.geometryObjects
    links = [robot.geometry_link(i) for i in range(len(geoms))]
    disabled = robot.srdf.disabled_collisions
    parents = list(robot.model.parents)
    skip_adjacent = robot.srdf_path is None
    attached = robot.attached_geometry
    pairs: list[BodyPair] = []
    for i in range(len(geoms)):
        for j in range(i + 1, len(geoms)):
            ji, jj = geoms[i].parentJoint, geoms[j].parentJoint
            n_attached = (i in attached) + (j in attached)
            if links[i] == links[j] or (ji == jj and n_attached != 1):
                continue
            if not n_attached and skip_adjacent and (parents[ji] == jj or parents[jj] == ji):
                continue
            key = frozenset((links[i], links[j]))
            if key in disabled or key in world.allowed:
                continue
            pairs.append(BodyPair(i, j, False, (links[i], links[j])))
    for i in range(len(geoms)):
        for k, o in enumerate(world.obstacles):
            if world.is_allowed(links[i], o.name):
                continue
            pairs.append(BodyPair(i, k, True, (links[i], o.name)))
    return pairs


class CollisionChecker(ABC):
    """Answers whether a configuration is collision-free, and which bodies touch if not.

    `checks` counts calls to `is_valid`; it is the planner's validity-check count.
    """

    backend: str = ""

    def __init__(self, robot: Robot, world: World, pairs: list[BodyPair] | None = None):
        self.robot = robot
        self.world = world
        self.pairs = body_pairs(robot, world) if pairs is None else pairs
        # padding the geometry does not hold (meshes, `Robot.geometry_margins`), per pair
        # [m]: a pair closer than this collides, in every backend
        m = robot.geometry_margins
        self.padding = np.array(
            [m[p.a] + (0.0 if p.b_is_obstacle else m[p.b]) for p in self.pairs], dtype=float
        )
        self.checks = 0

    @abstractmethod
    def is_valid(self, q: np.ndarray) -> bool:
        """True if `q` (dof,) is free of collisions (limits are not checked here)."""

    @abstractmethod
    def colliding_pairs(self, q: np.ndarray) -> list[tuple[str, str]]:
        """The (body, body) names in collision at `q`, empty if free."""

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(robot={self.robot.name!r}, "
            f"obstacles={len(self.world.obstacles)}, "
            f"pairs={len(self.pairs)})"
        )
