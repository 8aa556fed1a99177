"""Cartesian paths: a frame follows straight lines through poses (MoveIt's computeCartesianPath).

Position moves linearly and orientation by slerp along each segment between waypoints.
The joint motion comes from Jacobian-based inverse kinematics, step by step: a damped
least-squares predictor `dq = J^T (J J^T + lambda^2 I)^-1 dx` plus null-space motion
`(I - J^+ J) h` towards clearance from obstacles and away from joint limits
(`planner.kinematics.clearance.ClearanceField`), then Newton corrections onto the pose
within the joint limits (`IkSolver.correct`). A step is accepted only if

- the corrector converges within the limits (else: joint limit, or singularity),
- no joint moves more than `jump_threshold` [rad] (MoveIt's jump threshold, but absolute
  and per step, so a flip is caught where it happens rather than against a mean),
- the frame stays within `line_tolerance` [m] and `orientation_tolerance` [rad] of the
  line at three points of the joint-space chord (a jump that stays small also fails here),
- the chord is certified collision-free (`CertifiedSegmentValidator`).

A failing step is halved (down to `1 / 2^halvings` of a nominal step) before the path
stops there: `fraction` is then the share of the line achieved. Deviations are measured
afterwards along the joint path densified at `deviation_step` [rad].
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from planner.collision import CertificateRule, make_checker
from planner.errors import GoalUnreachable, InvalidValue, StateInCollision
from planner.kinematics.clearance import ClearanceField
from planner.kinematics.ik import IkSettings, IkSolver
from planner.kinematics.kinematics import Kinematics
from planner.kinematics.linalg import damped_least_squares, pseudo_inverse
from planner.kinematics.workspace import workspace_reach
from planner.model.robot import Robot
from planner.planning.motion import CertifiedSegmentValidator
from planner.trajectory.certify import pair_clearance
from planner.world.world import World


class CartesianStop(enum.Enum):
    """Why a Cartesian path ended."""

    COMPLETE = "complete"  # the whole line
    COLLISION = "collision"  # the next step is not certified collision-free
    JOINT_LIMIT = "joint_limit"  # the pose needs a joint beyond its limit
    SINGULARITY = "singularity"  # the corrector does not converge (the arm is singular)
    JUMP = "jump"  # the joints jump, or the frame leaves the line between steps


@dataclass(frozen=True)
class CartesianSettings:
    """Knobs of `plan_cartesian`; lengths [m], angles [rad]."""

    max_step: float = 0.005  # [m] largest position change of the frame per step
    max_rotation_step: float = 0.05  # [rad] largest orientation change per step
    halvings: int = 6  # a failing step is halved this many times before the path stops
    jump_threshold: float = 0.1  # [rad] largest change of any joint in one step
    line_tolerance: float = 5e-4  # [m] frame position off the line between steps
    orientation_tolerance: float = 5e-3  # [rad] frame orientation off the slerp between steps
    ik_iterations: int = 12  # Newton corrections per step
    null_space_step: float = 0.01  # [rad] largest null-space joint motion per step
    clearance_influence: float = 0.10  # [m] obstacles farther away do not push the arm
    rotation_length: float = 0.1  # [m/rad] how a rotation counts in `fraction`
    deviation_step: float = 0.002  # [rad] densification of the reported deviations
    certify_tolerance: float = 1e-4  # [m]
    exact_margin: float = 0.02  # [m]

    def __post_init__(self):
        for name in (
            "max_step",
            "max_rotation_step",
            "jump_threshold",
            "line_tolerance",
            "orientation_tolerance",
            "rotation_length",
            "deviation_step",
            "certify_tolerance",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not (0 < v < math.inf):
                raise InvalidValue(f"Cartesian setting '{name}'", f"must be > 0, got {v!r}")
        for name in ("null_space_step", "clearance_influence", "exact_margin"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not v >= 0:
                raise InvalidValue(f"Cartesian setting '{name}'", f"must be >= 0, got {v!r}")
        for name in ("halvings", "ik_iterations"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise InvalidValue(f"Cartesian setting '{name}'", f"must be an int >= 1, got {v!r}")


@dataclass(frozen=True)
class CartesianResult:
    """The joint path (N, dof) of a Cartesian path, and how much of the line it achieves."""

    stop: CartesianStop
    fraction: float  # share of the line achieved, in [0, 1]
    frame: str
    joint_names: tuple[str, ...]
    path: np.ndarray  # (N, dof), first row the start; certified along straight segments
    waypoints: np.ndarray  # (K, 4, 4) T_world_frame: the start pose, then the given ones
    max_line_deviation: float  # [m] frame position off the line, along the densified path
    max_orientation_deviation: float  # [rad] off the slerped orientation, along it
    planning_time: float  # [s]
    steps: int  # accepted steps
    message: str = ""

    @property
    def complete(self) -> bool:
        """True if the whole line is achieved."""
        return self.stop is CartesianStop.COMPLETE

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready summary (the `planner cartesian --json` file)."""
        return {
            "complete": self.complete,
            "stop": self.stop.value,
            "fraction": self.fraction,
            "frame": self.frame,
            "joint_names": list(self.joint_names),
            "path": self.path.tolist(),
            "max_line_deviation": self.max_line_deviation,
            "max_orientation_deviation": self.max_orientation_deviation,
            "planning_time": self.planning_time,
            "steps": self.steps,
            "message": self.message,
        }


class CartesianLine:
    """The line through the poses (K, 4, 4): position linear, orientation slerp per segment.

    Parameterised by `u` [m]: a segment counts `|dp| + rotation_length * angle`.
    """

    def __init__(self, poses: np.ndarray, rotation_length: float):
        self.p = poses[:, :3, 3].copy()
        self.R = poses[:, :3, :3].copy()
        self.w = [pin.log3(a.T @ b) for a, b in zip(self.R[:-1], self.R[1:], strict=True)]
        dp = np.linalg.norm(np.diff(self.p, axis=0), axis=1)
        angles = np.array([np.linalg.norm(w) for w in self.w])
        self.lengths = dp + rotation_length * angles
        self.knots = np.r_[0.0, np.cumsum(self.lengths)]

    @property
    def length(self) -> float:
        """Total length [m]."""
        return float(self.knots[-1])

    def segment(self, u: float) -> tuple[int, float]:
        """(segment index, lambda in [0, 1]) at `u`."""
        k = int(np.clip(np.searchsorted(self.knots, u, side="right") - 1, 0, len(self.w) - 1))
        d = self.lengths[k]
        return k, (float(np.clip((u - self.knots[k]) / d, 0.0, 1.0)) if d > 0 else 1.0)

    def pose(self, u: float) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), rotation (3, 3)) at `u`."""
        k, lam = self.segment(u)
        p = self.p[k] + lam * (self.p[k + 1] - self.p[k])
        return p, self.R[k] @ pin.exp3(lam * self.w[k])

    def distance(self, p: np.ndarray, k: int) -> float:
        """Distance [m] from point `p` to segment k's straight line piece."""
        a, b = self.p[k], self.p[k + 1]
        d = b - a
        n2 = float(d @ d)
        lam = 0.0 if n2 == 0 else float(np.clip((p - a) @ d / n2, 0.0, 1.0))
        return float(np.linalg.norm(p - a - lam * d))


def _rotation_error(R: np.ndarray, R_ref: np.ndarray) -> float:
    """Angle [rad] between two rotations."""
    return float(np.linalg.norm(pin.log3(R_ref.T @ R)))


def check_waypoints(robot: Robot, frame_id: int, waypoints: Sequence) -> np.ndarray:
    """The waypoints as (K, 4, 4) transforms; raise on bad shapes, NaN, or a point out of reach."""
    try:
        T = np.array([np.asarray(w, dtype=float) for w in waypoints])
    except (TypeError, ValueError):
        raise InvalidValue("waypoints", "expected 4x4 transforms") from None
    if T.ndim != 3 or T.shape[1:] != (4, 4) or len(T) == 0:
        raise InvalidValue("waypoints", f"expected (K, 4, 4) transforms, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise InvalidValue("waypoints", "hold NaN or infinite values")
    for i, Ti in enumerate(T):
        R = Ti[:3, :3]
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
            raise InvalidValue(f"waypoint {i}", "rotation is not orthonormal")
    origin, reach = workspace_reach(robot, frame_id)
    frame = robot.model.frames[frame_id].name
    for Ti in T:
        beyond = float(np.linalg.norm(Ti[:3, 3] - origin)) - reach
        if beyond > 0:
            raise GoalUnreachable(frame, beyond, reach)
    return T


class _Stepper:
    """One step of the Cartesian path: predictor, corrector, jump, line and collision checks."""

    def __init__(self, robot: Robot, world: World, checker, frame_id: int, s: CartesianSettings):
        self.robot = robot
        self.s = s
        self.fid = frame_id
        self.kin = Kinematics(robot)
        self.solver = IkSolver(
            robot, frame_id, IkSettings(tolerance=1e-7, max_iterations=s.ik_iterations)
        )
        self.validator = CertifiedSegmentValidator(
            robot,
            pair_clearance(checker, "Cartesian moves"),
            CertificateRule(s.certify_tolerance, exact_margin=s.exact_margin),
        )
        self.field = (
            ClearanceField(robot, world, checker, influence=s.clearance_influence)
            if s.null_space_step > 0
            else None
        )

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(position, rotation) of the frame at q (copies)."""
        T = self.kin.frame_pose(q, self.fid)
        return T[:3, 3], T[:3, :3]

    def predict(self, q: np.ndarray, p: np.ndarray, R: np.ndarray) -> np.ndarray:
        """DLS step towards (p, R) plus null-space motion towards clearance, within limits."""
        J = self.kin.frame_jacobian(q, self.fid)
        pq, Rq = self.pose(q)
        dx = np.r_[p - pq, pin.log3(R @ Rq.T)]
        dq = damped_least_squares(J, dx, 0.05**2, 0.05**2)
        if self.field is not None and self.field.near(q):
            h = self.field.objective.gradient(q)
            Jp = pseudo_inverse(J)
            n = h - Jp @ (J @ h)
            peak = float(np.abs(n).max())
            if peak > 1e-12:
                dq += n * (self.s.null_space_step / peak)
        return np.clip(q + dq, self.robot.space.lower, self.robot.space.upper)

    def step(self, q: np.ndarray, line: CartesianLine, u0: float, u1: float):
        """(q at u1, None) if the step is accepted, else (None, the reason)."""
        p, R = line.pose(u1)
        q_pred = self.predict(q, p, R)
        T = pin.SE3(R, p)
        q_new = self.solver.correct(q_pred, T, self.s.ik_iterations)
        if q_new is None:
            lower, upper = self.robot.space.lower, self.robot.space.upper
            at_limit = np.any((q_pred <= lower + 1e-9) | (q_pred >= upper - 1e-9))
            return None, CartesianStop.JOINT_LIMIT if at_limit else CartesianStop.SINGULARITY
        if np.abs(q_new - q).max() > self.s.jump_threshold:
            return None, CartesianStop.JUMP
        for lam in (0.25, 0.5, 0.75):
            pm, Rm = self.pose(q + lam * (q_new - q))
            pl, Rl = line.pose(u0 + lam * (u1 - u0))
            if np.linalg.norm(pm - pl) > self.s.line_tolerance:
                return None, CartesianStop.JUMP
            if _rotation_error(Rm, Rl) > self.s.orientation_tolerance:
                return None, CartesianStop.JUMP
        if not self.validator.check(q, q_new):
            return None, CartesianStop.COLLISION
        return q_new, None


def _nominal_step(line: CartesianLine, k: int, s: CartesianSettings) -> float:
    """The step in `u` [m] on segment k: at most `max_step` of position, `max_rotation_step`."""
    dp = float(np.linalg.norm(line.p[k + 1] - line.p[k]))
    angle = float(np.linalg.norm(line.w[k]))
    n = max(1, math.ceil(max(dp / s.max_step, angle / s.max_rotation_step)))
    return float(line.lengths[k]) / n


def follow(stepper: _Stepper, q0: np.ndarray, line: CartesianLine):
    """Step along the line from q0: (joint path, u at each row, why it ended)."""
    s = stepper.s
    qs, us = [q0], [0.0]
    q, u = q0, 0.0
    while u < line.length - 1e-12:
        k, _ = line.segment(u + 1e-12)
        du = _nominal_step(line, k, s)
        end = float(line.knots[k + 1])
        reason = None
        for _ in range(s.halvings + 1):
            u1 = min(u + du, end)
            q_new, reason = stepper.step(q, line, u, u1)
            if q_new is not None:
                break
            du *= 0.5
        if q_new is None:
            return np.array(qs), np.array(us), reason
        q, u = q_new, u1
        qs.append(q)
        us.append(u)
    return np.array(qs), np.array(us), CartesianStop.COMPLETE


def deviations(
    stepper: _Stepper, line: CartesianLine, path: np.ndarray, us: np.ndarray
) -> tuple[float, float]:
    """Largest position and orientation deviation from the line along the densified path.

    Each chord is cut so that no joint step exceeds `deviation_step`; a state's reference
    is the line at `u` interpolated along its chord (orientation) and its segment's
    straight piece (position: distance to it).
    """
    worst_p = worst_r = 0.0
    for i in range(len(path) - 1):
        d = path[i + 1] - path[i]
        n = max(2, math.ceil(float(np.abs(d).max()) / stepper.s.deviation_step))
        for lam in np.linspace(0.0, 1.0, n + 1):
            u = us[i] + lam * (us[i + 1] - us[i])
            k, _ = line.segment(min(u, us[i + 1] - 1e-12) if us[i + 1] > us[i] else u)
            p, R = stepper.pose(path[i] + lam * d)
            worst_p = max(worst_p, line.distance(p, k))
            worst_r = max(worst_r, _rotation_error(R, line.pose(u)[1]))
    return worst_p, worst_r


def plan_cartesian(
    robot: Robot,
    world: World,
    start,
    frame: str,
    waypoints: Sequence,
    *,
    settings: CartesianSettings | None = None,
    checker=None,
) -> CartesianResult:
    """Move `frame` along straight lines from its pose at `start` through `waypoints`.

    Args:
        robot: the robot.
        world: its obstacles.
        start: the start configuration (dof,), collision-free.
        frame: the frame that follows the line (a link or frame name).
        waypoints: poses T_world_frame (4, 4) to pass through, in order.
        settings: step sizes, tolerances, null-space motion.
        checker: a collision checker of `robot` in `world` (coal backend); made when None.

    Returns:
        A `CartesianResult`; `fraction` < 1 when a collision, joint limit, singularity or
        jump ends the path early (the path then holds the part achieved).
    """
    t0 = time.perf_counter()
    s = settings or CartesianSettings()
    q0 = robot.space.check_configuration(start, "start")
    fid = robot.frame_id(frame)
    targets = check_waypoints(robot, fid, waypoints)
    checker = checker if checker is not None else make_checker(robot, world)
    if not checker.is_valid(q0):
        raise StateInCollision("start", checker.colliding_pairs(q0))
    stepper = _Stepper(robot, world, checker, fid, s)
    T_start = Kinematics(robot).frame_pose(q0, fid)
    line = CartesianLine(np.concatenate([T_start[None], targets]), s.rotation_length)
    path, us, stop = follow(stepper, q0, line)
    dev_p, dev_r = deviations(stepper, line, path, us)
    fraction = 1.0 if line.length == 0 else float(us[-1] / line.length)
    if stop is CartesianStop.COMPLETE:
        fraction = 1.0
    message = "" if stop is CartesianStop.COMPLETE else f"stopped at {fraction:.1%}: {stop.value}"
    return CartesianResult(
        stop,
        fraction,
        robot.model.frames[fid].name,
        tuple(robot.joint_names),
        path,
        np.concatenate([T_start[None], targets]),
        dev_p,
        dev_r,
        time.perf_counter() - t0,
        len(path) - 1,
        message,
    )


__all__ = [
    "CartesianLine",
    "CartesianResult",
    "CartesianSettings",
    "CartesianStop",
    "check_waypoints",
    "deviations",
    "follow",
    "plan_cartesian",
]
