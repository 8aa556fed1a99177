"""Motion certificates: conservative advancement over pair distance lower bounds.

For pair k, `rate[k] * |s_b - s_a|` bounds how much its distance can shrink between two
points s_a, s_b of a motion (for a straight joint-space segment, `W[k] @ |dq|` with the
pair motion weights W of `planner.model.reach`). A lower bound c on a pair's distance at
a state certifies every motion from it that shrinks the distance by at most c, so an
interval whose ends have bounds c_a, c_b is free where `c_a + c_b >= rate * (s_b - s_a)`
for every pair (Schwarzer, Saha and Latombe, "Adaptive dynamic collision checking for
single and multiple articulated robots in complex environments", IEEE T-RO 2005).

The rule, written once here and compiled for straight segments with the sphere
hierarchy (`kernels.certify_motion`, which must agree with it interval by interval):

1. bound both ends (the first is assumed valid; the last is checked);
2. take intervals breadth first. An interval is done when its ends certify it, or when
   every pair approaches by at most `tolerance` [m] over it (its ends are valid states:
   a collision inside it moves the colliding pair by at most `tolerance`);
3. else bound its midpoint, asking for each pair the clearance that certifies both
   halves (`need`); a pair the interval's ends certify already inherits `hi - half`
   there, uncomputed. Below `handoff` [m] of motion the midpoint asks the exact level
   for what the cheap level lacks (`finish`). A midpoint found in collision ends the
   certificate: the motion collides there.

The bounds come from a `ClearanceOracle`: a checker's `clearances`, which decides the
state's validity and fills lower bounds on its pairs' distances.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

PROVEN = 1e-12  # [m] a bound above this proves a pair apart (as `kernels.PROVEN`)


@dataclass(frozen=True)
class CertificateRule:
    """The knobs of a certificate: when an interval is done, when the exact level is asked."""

    tolerance: float = 1e-4  # [m] pair motion below which an interval is accepted
    handoff: float = 0.02  # [m] interval motion below which midpoints ask the exact level
    # [m] largest clearance asked of the exact geometry; a pair whose hulls touch is asked
    # whatever its need (no split gains a hull bound there)
    exact_margin: float = 0.02

    def __post_init__(self):
        for name in ("tolerance", "handoff", "exact_margin"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not v >= 0:
                raise ValueError(f"certificate {name} must be a number >= 0, got {v!r}")
        if not self.tolerance > 0:
            raise ValueError(f"certificate tolerance must be positive, got {self.tolerance!r}")

    @property
    def finishes(self) -> bool:
        """Whether midpoints ever ask the exact level (`handoff` above `tolerance`)."""
        return self.handoff > self.tolerance


@dataclass(frozen=True)
class MotionVerdict:
    """The certificate of one motion.

    `certified`: every state of the motion is collision-free up to the rule's tolerance.
    Otherwise `t` (in [0, 1] of the motion) and `state` locate a state found in
    collision, or `reason` says why the certificate stopped (a deadline, a budget).
    """

    certified: bool
    t: float | None = None
    state: np.ndarray | None = None
    reason: str = ""
    states: int = 0  # states bounded
    trace_t: np.ndarray | None = field(default=None, repr=False)  # (rows,) with `trace`
    trace_c: np.ndarray | None = field(default=None, repr=False)  # (rows, P) with `trace`

    @property
    def collides(self) -> bool:
        """True if a state of the motion was found in collision."""
        return self.t is not None

    def __bool__(self) -> bool:
        return self.certified


class ClearanceOracle(Protocol):
    """A checker's `clearances`: the state's verdict, and lower bounds on its pairs' distances."""

    def __call__(
        self,
        q: np.ndarray,
        need: np.ndarray,
        c: np.ndarray,
        *,
        finish: bool,
        decide: bool,
        exact_margin: float,
    ) -> bool:
        """Fill c with lower bounds at q (`PairClearance.clearances`); False if q collides."""
        ...


def advance(
    position: Callable[[float], np.ndarray],
    length: float,
    rate: np.ndarray,
    clearances: ClearanceOracle,
    rule: CertificateRule,
    *,
    deadline: float | None = None,
    budget: int | None = None,
    trace: bool = False,
) -> MotionVerdict:
    """Certify the motion `position(s)`, s in [0, length], by the rule of this module.

    `rate` (P,): pair k's distance shrinks by at most `rate[k] * |ds|`. `clearances`
    bounds a state's pairs (`ClearanceOracle`). Past `deadline` (a `time.perf_counter()`
    value) or after `budget` midpoints the certificate stops uncertified. With `trace`,
    the verdict holds each bounded state's s / length and clearances, in the order
    bounded (the first two rows are the ends).
    """
    P = len(rate)
    length = float(length)
    bfull = np.asarray(rate, dtype=float) * length
    handoff = rule.handoff if rule.finishes else 0.0
    tol, exact_margin = rule.tolerance, rule.exact_margin
    rows_t: list[float] = [0.0, 1.0]
    rows_c: list[np.ndarray] = [np.zeros(P), np.zeros(P)]
    clearances(position(0.0), bfull, rows_c[0], finish=False, decide=False, exact_margin=0.0)
    end = position(length)
    if not clearances(end, bfull, rows_c[1], finish=False, decide=True, exact_margin=0.0):
        return _verdict(False, 1.0, end, "", rows_t, rows_c, trace)
    np.maximum(rows_c[0], 0.0, out=rows_c[0])
    np.maximum(rows_c[1], 0.0, out=rows_c[1])
    queue = [(0.0, 1.0, 0, 1)]
    head = 0
    while head < len(queue):
        ta, tb, ra, rb = queue[head]
        head += 1
        b = bfull * (tb - ta)
        ca, cb = rows_c[ra], rows_c[rb]
        if np.all(ca + cb >= b) or b.max() <= tol:
            continue
        if deadline is not None and time.perf_counter() > deadline:
            return _verdict(False, None, None, "deadline", rows_t, rows_c, trace)
        if budget is not None and len(rows_t) - 2 >= budget:
            return _verdict(False, None, None, "budget", rows_t, rows_c, trace)
        tm = 0.5 * (ta + tb)
        qm = position(tm * length)
        half = 0.5 * b
        lo, hi = np.minimum(ca, cb), np.maximum(ca, cb)
        inherited = (lo + hi >= 2.0 * half) & (hi - half > PROVEN)
        need = np.where(inherited, -1.0, np.maximum(half - lo, 0.0))
        cm = np.where(inherited, hi - half, 0.0)
        rows_t.append(tm)
        rows_c.append(cm)
        finish = bool(b.max() <= handoff)
        if not clearances(qm, need, cm, finish=finish, decide=True, exact_margin=exact_margin):
            return _verdict(False, tm, qm, "", rows_t, rows_c, trace)
        np.maximum(cm, 0.0, out=cm)
        rm = len(rows_t) - 1
        queue.append((ta, tm, ra, rm))
        queue.append((tm, tb, rm, rb))
    return _verdict(True, None, None, "", rows_t, rows_c, trace)


def _verdict(certified, t, state, reason, rows_t, rows_c, trace) -> MotionVerdict:
    return MotionVerdict(
        certified,
        t,
        None if state is None else np.array(state, dtype=float),
        reason,
        len(rows_t),
        np.array(rows_t) if trace else None,
        np.array(rows_c) if trace else None,
    )


def segment(qa: np.ndarray, d: np.ndarray) -> Callable[[float], np.ndarray]:
    """The straight motion s -> qa + s d, s in [0, 1]."""
    return lambda s: qa + s * d


def first_collision(
    certify: Callable[[float], MotionVerdict], verdict: MotionVerdict, resolution: float
) -> MotionVerdict:
    """The earliest collision along a motion, within `resolution` of its parameter.

    `certify(t)` certifies the motion's prefix [0, t]; `verdict` is a collision found on
    the whole motion. Each pass certifies the prefix up to the collision found; a prefix
    that certifies ends it. A bisection finds *a* colliding state; users asking where a
    path fails want the first.
    """
    best = verdict
    while best.t is not None and best.t > resolution:
        prefix = certify(best.t - resolution)
        if prefix.t is None:
            break
        best = MotionVerdict(False, prefix.t * (best.t - resolution), prefix.state, "", best.states)
    return best


__all__ = [
    "CertificateRule",
    "ClearanceOracle",
    "MotionVerdict",
    "advance",
    "first_collision",
    "segment",
]
