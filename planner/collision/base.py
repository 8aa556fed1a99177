"""The collision contract: the tiers a checker can offer, and the pairs of bodies it tests.

Every checker answers state validity (`CollisionChecker`). A backend declares the
further tiers it implements by deriving from them, and consumers ask for a tier by its
type, never for a method by name:

- `PairClearance`: margin queries and lower bounds on the distance of every pair at a
  state (`clearances`, the certificates' oracle). With it comes `MotionCertification`,
  by the conservative advancement of `planner.collision.certificate`.
- `MotionCertification`: `certify_motion(qa, qb, rule) -> MotionVerdict`, a proof that
  a straight joint-space motion is collision-free, or the state where it is not.
- `CompiledDecisions`: the arrays and the exact call back of compiled planners
  (`planner.planning.rrt_connect`): only the sphere hierarchy has them.

What a consumer does without a tier is documented where it asks (docs/architecture.md,
"The collision contract"): without `MotionCertification`, paths are checked at discrete
steps (`MotionCheckSettings.verify_step`) and not reported certified; without
`CompiledDecisions`, RRT-Connect runs OMPL's; without `PairClearance`, constrained
planning and trajectory blends refuse the backend with an error naming what it lacks.
"""

from __future__ import annotations

import enum
from abc import ABC, abstractmethod
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from planner.collision.apart_pairs import never_in_contact
from planner.collision.certificate import CertificateRule, MotionVerdict, advance, segment
from planner.model.reach import pair_motion_weights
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


def body_pairs(robot: Robot, world: World, *, drop_apart: bool = True) -> list[BodyPair]:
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

    With `drop_apart`, self pairs proven never to collide over the one joint between them
    are left out (`planner.collision.apart_pairs`); the independent second backend keeps
    them (python-fcl checks every pair).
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
    if drop_apart:
        apart = never_in_contact(robot, pairs)
        pairs = [p for p in pairs if p.b_is_obstacle or (p.a, p.b) not in apart]
    return pairs


class CollisionChecker(ABC):
    """State validity, the tier every checker offers: whether a configuration is free.

    `checks` counts the states checked; it is the planner's validity-check count.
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

    def motion_states_valid(self, qa: np.ndarray, d: np.ndarray, ts: np.ndarray) -> bool:
        """True if every state qa + t d, t in ts, is collision-free, asked in the order of ts.

        One `is_valid` per state; a backend that decides states in batches overrides it.
        """
        return all(self.is_valid(qa + t * d) for t in ts)

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(robot={self.robot.name!r}, "
            f"obstacles={len(self.world.obstacles)}, "
            f"pairs={len(self.pairs)})"
        )


class MotionCertification(ABC):
    """The tier of certified motion: a straight joint-space motion proven free, or not."""

    @abstractmethod
    def certify_motion(
        self,
        qa: np.ndarray,
        qb: np.ndarray,
        rule: CertificateRule,
        *,
        deadline: float | None = None,
        trace: bool = False,
    ) -> MotionVerdict:
        """The certificate of the motion qa -> qb (qa assumed valid; qb is checked).

        Up to `rule.tolerance` [m] of pair motion: a collision the certificate may miss
        moves the colliding bodies towards each other by at most that much. With `trace`,
        the verdict holds the states bounded and their clearances.
        """


class PairClearance(MotionCertification):
    """The tier of pair distances and margins, and with it certified motion.

    `clearances` is the certificates' oracle; `certify_motion` runs the conservative
    advancement of `planner.collision.certificate` on it (a backend with a faster way
    overrides it, and must agree with it).
    """

    robot: Robot
    pairs: list[BodyPair]

    @abstractmethod
    def is_valid_with_margins(
        self, q: np.ndarray, margins: np.ndarray, *, exact: bool = False
    ) -> bool:
        """True if every pair k is at least `margins[k]` [m] apart at `q`.

        Conservative geometry (convex hulls, spheres) may answer False for a pair that has
        the margin; with `exact=True` the exact geometry answers. A negative margin asks
        nothing of its pair, except that the exact geometry may still check it for
        collision (coal's mesh queries take no negative margin).
        """

    @abstractmethod
    def clearances(
        self,
        q: np.ndarray,
        need: np.ndarray,
        c: np.ndarray,
        *,
        finish: bool,
        decide: bool,
        exact_margin: float,
    ) -> bool:
        """Lower bounds c (P,) [m] on the pairs' distances at q; False if q collides.

        Pair k is bounded at least to `need[k]` where the backend's cheap level can;
        `need[k] < 0` skips it (the caller has set c[k]). With `finish` the exact level
        is asked for what the cheap level lacks (exact distances for needs up to
        `exact_margin`). With `decide`, the answer is the state's validity; without,
        the caller knows q valid and only the bounds matter.
        """

    @abstractmethod
    def clearance(self, q: np.ndarray) -> float:
        """The smallest exact distance [m] over all checked pairs at `q` (< 0 in collision)."""

    @cached_property
    def motion_weights(self) -> np.ndarray:
        """W (P, dof): pair k's distance shrinks by at most W[k] @ |dq| over a motion dq."""
        W = np.ascontiguousarray(pair_motion_weights(self.robot, self.pairs), dtype=float)
        W.flags.writeable = False
        return W

    def certify_motion(
        self,
        qa: np.ndarray,
        qb: np.ndarray,
        rule: CertificateRule,
        *,
        deadline: float | None = None,
        trace: bool = False,
    ) -> MotionVerdict:
        """`certificate.advance` along the segment, on `clearances` (see `MotionCertification`)."""
        qa = np.asarray(qa, dtype=float)
        d = self.robot.space.difference(qa, np.asarray(qb, dtype=float))
        rate = self.motion_weights @ np.abs(d)
        return advance(
            segment(qa, d), 1.0, rate, self.clearances, rule, deadline=deadline, trace=trace
        )


class CompiledDecisions(ABC):
    """The tier of compiled planners: the sphere kernels' arrays and the exact call back.

    `decide_arrays` are the arrays `kernels.decide_motion` takes; `exact_query` answers
    the call backs of `planner.collision.callback` for states the spheres leave open.
    """

    robot: Robot
    pairs: list[BodyPair]
    checks: int
    decided_free: int
    decided_colliding: int
    exact_checks: int

    @property
    @abstractmethod
    def decide_arrays(self) -> tuple:
        """(jf, ji, sp, ix, of, ot, og, pr, wf, wb, need, bound): see `kernels`."""

    @abstractmethod
    def exact_query(self, kind: int, q: np.ndarray, marks: np.ndarray, pairs: np.ndarray) -> int:
        """The answer (1 pass, 0 fail) to a call back of `kind` (`callback`) at q.

        `pairs` lists the pairs `marks` marks (> 0), in the order the kind asks for.
        """
