"""Time parameterisation of a certified path: `time_parameterize(robot, path, limits)`.

The executed curve is the certified curve. The path's straight segments are certified
by the planner; the time-optimal method blends each corner with a circular arc within
`max_deviation` of it, certifies the arc (`planner.trajectory.certify`), halves the
deviation of an arc that fails (up to `tighten_steps` times) and otherwise stops at
that waypoint. The time law then keeps every joint within its velocity and acceleration
limits at every instant (`planner.trajectory.timing`). The jerk-limited method stops at
every corner and runs Ruckig rest-to-rest along each segment.
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planner.collision import CertificateRule, make_checker
from planner.errors import InvalidValue, PlannerError, warn
from planner.model.robot import Robot
from planner.planning.motion import CertifiedSegmentValidator
from planner.planning.settings import choice
from planner.trajectory.certify import ArcCertifier, pair_clearance
from planner.trajectory.limits import JointLimitsSpec, Limits, robot_limits
from planner.trajectory.path import (
    Arc,
    BlendedPath,
    Line,
    blended_path,
    corner_arc,
    distinct_waypoints,
    reach,
    unwrap,
)
from planner.trajectory.timing import TimeLaw, jerk_limited_law, line_bounds, time_optimal_law
from planner.trajectory.trajectory import CertificationReport, Trajectory
from planner.world.world import World


class Method(enum.StrEnum):
    """How the path is timed."""

    TIME_OPTIMAL = "time-optimal"  # velocity + acceleration limits, certified blends
    JERK_LIMITED = "jerk-limited"  # + jerk limits, Ruckig, stops at every corner


@dataclass(frozen=True)
class TrajectorySettings:
    """Knobs of `time_parameterize`."""

    method: Method = Method.TIME_OPTIMAL
    max_deviation: float = 0.2  # [rad] largest joint-space distance of a blend from its corner
    curvature_headroom: float = 1.0  # blends as large as needed to allow this x top speed^2
    tighten_steps: int = 4  # halvings of a failing blend's deviation before stopping there
    certify_tolerance: float = 1e-4  # [m] motion below which a certified interval stops splitting
    exact_margin: float = 0.02  # [m] largest certificate margin asked of the exact meshes
    query_budget: int = 200  # collision queries per blend before it counts as failing
    certify_segments: bool = False  # also certify the input's straight segments (raise if not)

    def __post_init__(self):
        object.__setattr__(self, "method", choice(Method, self.method, "trajectory method"))
        for name in ("max_deviation", "exact_margin", "curvature_headroom"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not v >= 0:
                raise InvalidValue(f"trajectory setting '{name}'", f"expected >= 0, got {v!r}")
        if not (isinstance(self.certify_tolerance, int | float) and self.certify_tolerance > 0):
            raise InvalidValue(
                "trajectory setting 'certify_tolerance'",
                f"must be > 0, got {self.certify_tolerance}",
            )
        for name in ("tighten_steps", "query_budget"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise InvalidValue(
                    f"trajectory setting '{name}'", f"expected an int >= 0, got {v!r}"
                )


def check_path(robot: Robot, path) -> np.ndarray:
    """The path as a finite (N, dof) array within the joint limits; raise `InvalidValue`."""
    try:
        p = np.array(path, dtype=float)
    except (TypeError, ValueError):
        raise InvalidValue("path", "not an array of numbers") from None
    if p.ndim != 2 or p.shape[1] != robot.dof or len(p) == 0:
        raise InvalidValue("path", f"expected shape (N, {robot.dof}), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InvalidValue("path", "holds NaN or infinite values")
    limit_violation = robot.space.limit_violation
    for i, q in enumerate(p):
        bad = limit_violation(q, tol=1e-7)
        if bad is not None:
            j = robot.joints[bad[0]]
            raise InvalidValue(
                f"path[{i}]", f"joint '{j.name}' = {bad[1]!r} is outside [{j.lower}, {j.upper}]"
            )
    return p


def resolve_limits(robot: Robot, limits: Limits | JointLimitsSpec | None) -> Limits:
    """`limits` for `robot`: given `Limits` checked against its joints, else built from a spec."""
    if limits is None or isinstance(limits, JointLimitsSpec):
        return robot_limits(robot, limits)
    if not isinstance(limits, Limits):
        raise InvalidValue("limits", f"expected Limits or JointLimitsSpec, got {type(limits)}")
    if list(limits.joint_names) != robot.joint_names:
        raise InvalidValue(
            "limits", f"are for joints {list(limits.joint_names)}, not {robot.joint_names}"
        )
    return limits


def blend_reach(
    q_prev: np.ndarray, q: np.ndarray, q_next: np.ndarray, limits: Limits, headroom: float
) -> float:
    """How far from corner `q` a blend must reach [rad] not to slow the motion down.

    An arc of radius r asks joint i for about `|n_i| w^2 / r` of acceleration at path
    speed w (n: the unit direction towards the arc's centre); at the lines' top speed V
    that is `a_i / headroom` for `r = headroom V^2 max_i |n_i| / a_i`. Larger arcs cost
    certification queries and gain nothing.
    """
    u1 = (q - q_prev) / np.linalg.norm(q - q_prev)
    u2 = (q_next - q) / np.linalg.norm(q_next - q)
    n = u2 - u1
    size = float(np.linalg.norm(n))
    if size < 1e-12:
        return 0.0
    V = min(line_bounds(u1, limits.velocity), line_bounds(u2, limits.velocity))
    radius = headroom * V * V * float(np.max(np.abs(n / size) / limits.acceleration))
    half = 0.5 * math.acos(min(1.0, max(-1.0, float(u1 @ u2))))
    return radius * math.tan(half)


def _certified_blends(
    waypoints: np.ndarray,
    limits: Limits,
    settings: TrajectorySettings,
    certifier: ArcCertifier,
) -> tuple[list[Arc | None], int]:
    """The certified blend at each waypoint (None: stop, or no corner), and how many were cut.

    A blend that fails is made to reach half as far from its corner, `tighten_steps` times.
    """
    arcs: list[Arc | None] = [None] * len(waypoints)
    tightened = 0
    if settings.method is Method.JERK_LIMITED or settings.max_deviation == 0:
        return arcs, 0
    for i in range(1, len(waypoints) - 1):
        a, q, b = waypoints[i - 1], waypoints[i], waypoints[i + 1]
        cap = blend_reach(a, q, b, limits, settings.curvature_headroom)
        for attempt in range(settings.tighten_steps + 1):
            arc = corner_arc(a, q, b, settings.max_deviation, i, max_reach=cap)
            if arc is None:
                break
            if certifier.check(arc).free:
                arcs[i] = arc
                tightened += attempt > 0
                break
            cap = 0.5 * reach(arc)
    return arcs, tightened


def _check_segments(robot: Robot, checker, waypoints: np.ndarray, settings) -> None:
    """Raise `PlannerError` unless every straight segment of `waypoints` is certified free."""
    validator = CertifiedSegmentValidator(
        robot,
        pair_clearance(checker, "certifying trajectory segments"),
        CertificateRule(settings.certify_tolerance, exact_margin=settings.exact_margin),
    )
    if not checker.is_valid(waypoints[0]):
        raise PlannerError("path[0] is in collision")
    for i in range(len(waypoints) - 1):
        if not validator.check(waypoints[i], waypoints[i + 1]):
            raise PlannerError(f"path segment {i} -> {i + 1} is not certified collision-free")


def _stop_rows(stop_at: Sequence[int], n: int, kept: np.ndarray) -> set[int]:
    """Rows of the distinct waypoints at which to stop, from rows of the input path."""
    out = set()
    for i in stop_at:
        if isinstance(i, bool) or not isinstance(i, int | np.integer) or not 0 <= i < n:
            raise InvalidValue("stop_at", f"expected row indices in [0, {n}), got {i!r}")
        out.add(int(np.searchsorted(kept, i, side="right") - 1))
    return out


def _resting(waypoint: np.ndarray) -> tuple[BlendedPath, TimeLaw]:
    """A path that does not move: one line of length 0, a law of duration 0."""
    u = np.zeros_like(waypoint)
    u[0] = 1.0
    path = BlendedPath((Line(waypoint, u, 0.0),), np.zeros(2), np.vstack([waypoint, waypoint]), ())
    return path, TimeLaw(np.zeros(2), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1))


def time_parameterize(
    robot: Robot,
    path,
    limits: Limits | JointLimitsSpec | None = None,
    *,
    world: World | None = None,
    checker=None,
    settings: TrajectorySettings | None = None,
    stop_at: Sequence[int] = (),
) -> Trajectory:
    """A trajectory along `path` (N, dof) within `limits`, at rest at both ends, certified.

    Args:
        robot: the robot.
        path: waypoints (N, dof) whose straight segments are certified collision-free
            (`PlanResult.path`); with `settings.certify_segments` they are certified here.
        limits: `Limits`, or a `JointLimitsSpec` (joint-limits file entries and MoveIt
            scaling factors), or None: the URDF's velocities and default accelerations.
        world: the obstacles the blends are certified against (default: none, only
            self-collisions); ignored when `checker` is given.
        checker: a collision checker of `robot` in its world (coal backend); made from
            `world` when None.
        settings: method, blend deviation, certification knobs.
        stop_at: indices of `path` rows where the trajectory comes to rest (e.g. where a
            free-space path meets a Cartesian approach that must stay on its line).
    """
    t0 = time.perf_counter()
    settings = settings or TrajectorySettings()
    lim = resolve_limits(robot, limits)
    if lim.defaults_message():
        warn(lim.defaults_message())
    raw = check_path(robot, path)
    waypoints, kept = distinct_waypoints(unwrap(robot, raw))
    stops = _stop_rows(stop_at, len(raw), kept)
    if len(waypoints) < 2:
        bpath, law = _resting(waypoints[0])
        report = CertificationReport(True, 0, 0, 0, 0, 0.0)
        return Trajectory(tuple(robot.joint_names), bpath, law, lim, settings.method.value, report)
    if checker is None:
        checker = make_checker(robot, world if world is not None else World())
    if settings.certify_segments:
        _check_segments(robot, checker, waypoints, settings)
    certifier = ArcCertifier(
        robot,
        checker,
        tolerance=settings.certify_tolerance,
        exact_margin=settings.exact_margin,
        budget=settings.query_budget,
    )
    arcs, tightened = _certified_blends(waypoints, lim, settings, certifier)
    arcs = [None if i in stops else a for i, a in enumerate(arcs)]
    bpath = blended_path(waypoints, arcs)
    if settings.method is Method.JERK_LIMITED:
        law = jerk_limited_law(bpath, lim)
    else:
        law = time_optimal_law(bpath, lim)
    report = CertificationReport(
        certified=True,
        arcs=len(bpath.arcs),
        tightened=tightened,
        stops=len(bpath.stops),
        queries=certifier.queries,
        max_deviation=max((a.deviation for a in bpath.arcs), default=0.0),
    )
    return Trajectory(
        tuple(robot.joint_names),
        bpath,
        law,
        lim,
        settings.method.value,
        report,
        computation_time=time.perf_counter() - t0,
    )


__all__ = [
    "Method",
    "TrajectorySettings",
    "check_path",
    "resolve_limits",
    "time_parameterize",
]
