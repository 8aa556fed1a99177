"""Certifying the blends of a path: conservative advancement along a circular arc.

The straight pieces of a blended path are pieces of the planner's certified segments.
An arc leaves them, so it is certified on its own, the way `CertifiedSegmentValidator`
certifies a straight segment (Schwarzer, Saha and Latombe 2005, with margin queries in
place of distance queries). Along the arc, joint i moves at most `L_i |sigma_b -
sigma_a|` between arc lengths `sigma_a` and `sigma_b`, with `L_i` the largest `|dq_i/ds|`
on the arc (exact, `Arc.tangent_bound`). Pair k's distance then shrinks by at most
`W[k] @ L |sigma_b - sigma_a|` (`pair_motion_weights`), so an interval whose ends have
certified margins `c_a`, `c_b` is free if `c_a + c_b >= W @ L (sigma_b - sigma_a)`.
Otherwise its midpoint is asked for the margin that certifies both halves (convex hulls
or the sphere hierarchy first, the exact meshes for margins up to `exact_margin`), and
the interval is split. Splitting stops at `tolerance` [m] of motion, as for segments.

The arc's ends lie on certified segments, so they are valid with margin 0.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from planner.model.robot import Robot
from planner.planning.motion import pair_motion_weights
from planner.trajectory.path import Arc

_WEIGHTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # checker -> W (npairs, dof)


def checker_weights(robot: Robot, checker) -> np.ndarray:
    """`pair_motion_weights` of a checker's pairs, computed once per checker (about 4 ms)."""
    W = _WEIGHTS.get(checker)
    if W is None:
        W = np.ascontiguousarray(pair_motion_weights(robot, checker.pairs))
        W.flags.writeable = False
        _WEIGHTS[checker] = W
    return W


@dataclass(frozen=True)
class ArcCheck:
    """The verdict on one arc, and the collision queries it took."""

    free: bool
    queries: int


class ArcCertifier:
    """Certifies circular arcs in joint space against a checker's pairs (coal backend).

    `budget` caps the margin queries per arc: an arc that needs more (it grazes an
    obstacle) is reported not free, and the caller tightens it.
    """

    def __init__(
        self,
        robot: Robot,
        checker,
        *,
        tolerance: float = 1e-4,  # [m] motion below which an interval stops splitting
        exact_margin: float = 0.02,  # [m] largest margin asked of the exact meshes
        budget: int = 200,  # margin queries per arc
    ):
        self.robot = robot
        self.checker = checker
        self.W = checker_weights(robot, checker)
        self.tolerance = float(tolerance)
        self.exact_margin = float(exact_margin)
        self.budget = int(budget)
        self._bounds = getattr(checker, "clearance_bounds", None)
        self._with_margins = getattr(checker, "exact_margins", checker.is_valid_with_margins)
        self._zero = np.zeros(len(self.W))
        self.queries = 0

    def __repr__(self) -> str:
        return f"ArcCertifier(pairs={len(self.W)}, tolerance={self.tolerance:g})"

    def check(self, arc: Arc) -> ArcCheck:
        """Whether the whole arc is collision-free (its ends assumed valid)."""
        b_unit = self.W @ arc.tangent_bound()  # (npairs,) [m] per rad of arc length
        queue = [(0.0, arc.length, self._zero, self._zero)]
        head = queries = 0
        while head < len(queue):
            sa, sb, ca, cb = queue[head]
            head += 1
            b = b_unit * (sb - sa)
            if b.max() <= self.tolerance or np.all(ca + cb >= b):
                continue
            if queries >= self.budget:
                return self._done(False, queries)
            sm = 0.5 * (sa + sb)
            qm = arc.position(np.array([sm]))[0]
            need = np.maximum(0.5 * b - np.minimum(ca, cb), 0.0)
            queries += 1
            verdict, cm = self._margin(qm, need)
            if verdict is None:
                return self._done(False, queries)
            if verdict:
                continue
            queue.append((sa, sm, ca, cm))
            queue.append((sm, sb, cm, cb))
        return self._done(True, queries)

    def _margin(self, q: np.ndarray, need: np.ndarray) -> tuple[bool | None, np.ndarray]:
        """(True: q has the margins `need`; False: valid, split; None: in collision), margins."""
        cm = self._zero
        if self._bounds is not None:
            lb = self._bounds(q, need)
            if np.all(lb >= need):
                return True, need
            cm = np.maximum(lb, 0.0)
            need = np.where(lb >= need, 0.0, need)
        with_margins = self._with_margins
        if with_margins(q, need):
            return True, np.maximum(cm, need)
        # margins on the exact meshes imply validity: ask them first, validity only if short
        if need.max() <= self.exact_margin and with_margins(q, need, exact=True):
            return True, np.maximum(cm, need)
        return (False if self.checker.is_valid(q) else None), cm

    def _done(self, free: bool, queries: int) -> ArcCheck:
        """Count the queries and give the verdict."""
        self.queries += queries
        return ArcCheck(free, queries)


__all__ = ["ArcCertifier", "ArcCheck", "checker_weights"]
