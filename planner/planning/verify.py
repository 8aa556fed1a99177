"""Checks of a whole path: its certificate, and the independent re-check.

`certify_path` audits any path (from this planner or another) with the certificate that
planning uses, segment by segment. `recheck_path` is the acceptance test of every path
the planner returns in the tests: it does not share the planner's motion validator
(uniform joint-space steps, python-fcl's narrow phase by default), so a path that
passes here was not merely checked twice the same way; `recheck_segments` is the same
check, segment by segment.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.collision import (
    CertificateRule,
    CollisionChecker,
    MotionCertification,
    PairClearance,
    make_checker,
)
from planner.collision.certificate import first_collision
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
    limit_violation = robot.space.limit_violation
    for i, q in enumerate(states):
        bad = limit_violation(q, tol=1e-7)
        if bad is not None:
            j = robot.joints[bad[0]]
            msg = f"joint '{j.name}' = {bad[1]:.6g} outside [{j.lower:.6g}, {j.upper:.6g}]"
            return PathCheck(False, i + 1, q, (), msg)
        if not checker.is_valid(q):
            return PathCheck(False, i + 1, q, tuple(checker.colliding_pairs(q)))
    return PathCheck(True, len(states))


@dataclass(frozen=True)
class SegmentCollision:
    """Where a segment collides: `t` in [0, 1] along it, the state, and a colliding pair."""

    t: float
    state: np.ndarray
    pair: tuple[str, str] | None


@dataclass(frozen=True)
class SegmentCertificate:
    """The verdict on segment `index` (path[index] -> path[index + 1])."""

    index: int
    certified: bool
    collision: SegmentCollision | None = None
    reason: str = ""  # why it is not certified, where no collision was found

    def to_dict(self) -> dict:
        """JSON-ready: `index`, `certified`, and `collision` (t, pair, state) or `reason`."""
        out: dict = {"index": self.index, "certified": self.certified}
        if self.collision is not None:
            c = self.collision
            out["collision"] = {
                "t": c.t,
                "pair": None if c.pair is None else list(c.pair),
                "state": c.state.tolist(),
            }
        if self.reason:
            out["reason"] = self.reason
        return out


@dataclass(frozen=True)
class PathCertificate:
    """The verdict on every segment of a path, and how it was reached."""

    certified: bool
    segments: tuple[SegmentCertificate, ...]
    method: str  # "certificate" or "independent"
    tolerance: float  # [m] certificate: pair motion; independent: joint-space step [rad]

    @property
    def failing(self) -> list[int]:
        """Indices of the segments that are not certified."""
        return [s.index for s in self.segments if not s.certified]

    def to_dict(self) -> dict:
        """JSON-ready summary (`planner verify --json`)."""
        return {
            "certified": self.certified,
            "method": self.method,
            "tolerance": self.tolerance,
            "segments": [s.to_dict() for s in self.segments],
        }


def _state_failure(robot: Robot, checker: CollisionChecker, q: np.ndarray) -> tuple[str, bool]:
    """(reason, in collision) for a waypoint: ("", False) when it is valid."""
    bad = robot.space.limit_violation(q, tol=1e-7)
    if bad is not None:
        j = robot.joints[bad[0]]
        return f"joint '{j.name}' = {bad[1]:.6g} outside [{j.lower:.6g}, {j.upper:.6g}]", False
    if not checker.is_valid(q):
        return "in collision", True
    return "", False


def _pair(checker: CollisionChecker, q: np.ndarray) -> tuple[str, str] | None:
    pairs = checker.colliding_pairs(q)
    if not pairs:
        return None
    a, b = pairs[0]
    return a, b


def certify_path(
    robot: Robot,
    path: np.ndarray,
    checker: CollisionChecker,
    rule: CertificateRule,
) -> PathCertificate:
    """Certify every segment of `path` (N, dof) with the certificate planning uses.

    Every waypoint is checked (limits, collisions); every segment is certified from its
    first waypoint (`MotionCertification.certify_motion`). Where a segment collides, the
    earliest colliding state found (within the tolerance's share of the segment) is
    reported with a colliding pair. A segment with a waypoint out of its limits is not
    certified, for that reason. The checker must certify motion (`MotionCertification`).
    """
    if not isinstance(checker, MotionCertification):
        raise TypeError(f"{type(checker).__name__} does not certify motion")
    path = np.asarray(path, dtype=float)
    states = [_state_failure(robot, checker, q) for q in path]
    segments = []
    for k in range(len(path) - 1):
        (why_a, hit_a), (why_b, hit_b) = states[k], states[k + 1]
        if hit_a:
            segments.append(_collision(k, 0.0, path[k], checker))
        elif why_a or (why_b and not hit_b):
            which, why = (k, why_a) if why_a else (k + 1, why_b)
            segments.append(SegmentCertificate(k, False, reason=f"waypoint {which}: {why}"))
        else:  # a colliding end is the certificate's to find, with any earlier collision
            segments.append(_certify_segment(k, path[k], path[k + 1], checker, rule, robot))
    certified = all(s.certified for s in segments) and not any(w for w, _ in states)
    return PathCertificate(certified, tuple(segments), "certificate", float(rule.tolerance))


def _collision(k: int, t: float, q: np.ndarray, checker) -> SegmentCertificate:
    return SegmentCertificate(k, False, SegmentCollision(float(t), np.array(q), _pair(checker, q)))


def _certify_segment(k, qa, qb, checker, rule, robot) -> SegmentCertificate:
    verdict = checker.certify_motion(qa, qb, rule)
    if verdict.certified:
        return SegmentCertificate(k, True)
    if not verdict.collides:
        return SegmentCertificate(k, False, reason=verdict.reason or "not certified")
    d = robot.space.difference(qa, qb)
    W = checker.motion_weights if isinstance(checker, PairClearance) else None
    motion = float((W @ np.abs(d)).max()) if W is not None and len(W) else 1.0
    resolution = min(0.5, rule.tolerance / max(motion, 1e-12))
    earliest = first_collision(
        lambda t: checker.certify_motion(qa, qa + t * d, rule), verdict, resolution
    )
    assert earliest.t is not None and earliest.state is not None  # a collision's
    return _collision(k, float(earliest.t), earliest.state, checker)


def recheck_segments(
    robot: Robot,
    world: World,
    path: np.ndarray,
    *,
    step: float = 0.005,
    backend: str = "python-fcl",
) -> PathCertificate:
    """Each segment checked at `step` [rad] (L2) by another backend: a second opinion.

    A segment's states are its first waypoint (for the first segment) and then
    `interpolate_path`'s; its first failing state is its collision, or, out of the joint
    limits, its reason.
    """
    path = np.asarray(path, dtype=float)
    checker = make_checker(robot, world, backend)
    segments = []
    for k in range(len(path) - 1):
        qa, qb = path[k], path[k + 1]
        d = robot.space.difference(qa, qb)
        n = max(1, int(np.ceil(np.linalg.norm(d) / step)))
        verdict = SegmentCertificate(k, True)
        for i in range(0 if k == 0 else 1, n + 1):
            q = qa + d * (i / n)
            why, hit = _state_failure(robot, checker, q)
            if hit:
                verdict = _collision(k, i / n, q, checker)
                break
            if why:
                verdict = SegmentCertificate(k, False, reason=f"at t = {i / n:.6g}: {why}")
                break
        segments.append(verdict)
    certified = all(s.certified for s in segments) and (
        len(path) != 1 or not any(_state_failure(robot, checker, path[0]))
    )
    return PathCertificate(certified, tuple(segments), "independent", float(step))
