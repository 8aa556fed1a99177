"""Certifying the blends of a path: conservative advancement along a circular arc.

The straight pieces of a blended path are pieces of the planner's certified segments.
An arc leaves them, so it is certified on its own, by the rule that certifies straight
segments (`planner.collision.certificate.advance`). Along the arc, joint i moves at most
`L_i |sigma_b - sigma_a|` between arc lengths `sigma_a` and `sigma_b`, with `L_i` the
largest `|dq_i/ds|` on the arc (exact, `Arc.tangent_bound`). Pair k's distance then
shrinks by at most `W[k] @ L |sigma_b - sigma_a|` (the checker's `motion_weights`): that
is the rate the rule advances with, on the checker's pair clearances.
"""

from __future__ import annotations

from dataclasses import dataclass

from planner.collision import CertificateRule, CollisionChecker, PairClearance
from planner.collision.certificate import advance
from planner.errors import InvalidValue
from planner.model.robot import Robot
from planner.trajectory.path import Arc


@dataclass(frozen=True)
class ArcCheck:
    """The verdict on one arc, and the states it bounded."""

    free: bool
    queries: int


def pair_clearance(checker: CollisionChecker, what: str) -> PairClearance:
    """`checker` if it offers pair clearances; else an error naming what needs them."""
    if not isinstance(checker, PairClearance):
        name = checker.backend or type(checker).__name__
        raise InvalidValue(
            "collision backend",
            f"{what} needs pair clearances (margins, certified motion), which {name} "
            "does not offer: use coal",
        )
    return checker


class ArcCertifier:
    """Certifies circular arcs in joint space against a checker's pairs.

    `budget` caps the states bounded per arc: an arc that needs more (it grazes an
    obstacle) is reported not free, and the caller tightens it.
    """

    def __init__(
        self,
        robot: Robot,
        checker,
        *,
        tolerance: float = 1e-4,  # [m] motion below which an interval stops splitting
        exact_margin: float = 0.02,  # [m] largest clearance asked of the exact meshes
        budget: int = 200,  # states bounded per arc
    ):
        self.robot = robot
        self.checker = pair_clearance(checker, "certifying trajectory blends")
        self.rule = CertificateRule(tolerance, exact_margin=exact_margin)
        self.budget = int(budget)
        self.queries = 0

    def __repr__(self) -> str:
        return f"ArcCertifier(pairs={len(self.checker.pairs)}, tolerance={self.rule.tolerance:g})"

    def check(self, arc: Arc) -> ArcCheck:
        """Whether the whole arc is collision-free (its start assumed valid)."""
        rate = self.checker.motion_weights @ arc.tangent_bound()  # [m] per rad of arc length
        verdict = advance(
            lambda s: arc.position([s])[0],
            arc.length,
            rate,
            self.checker.clearances,
            self.rule,
            budget=self.budget,
        )
        self.queries += verdict.states
        return ArcCheck(verdict.certified, verdict.states)


__all__ = ["ArcCertifier", "ArcCheck", "pair_clearance"]
