"""Null-space motion: secondary objectives, recursive priorities and the big task vector.

A redundant arm can move without moving its end effector: `N = I - J^+ J` projects any
joint motion `h` onto that self-motion, so `dq = J^+ dx + beta N h` does the primary
task and, as far as the remaining freedom allows, the secondary one (Liegeois,
"Automatic supervisory control of the configuration and behavior of multibody
mechanisms", IEEE SMC 1977). The objectives `h = grad w(q)` here:

- joint-limit clearance, `w = -1/(2n) sum ((q_i - mid_i) / range_i)^2` (Liegeois 1977);
- manipulability, `w = sqrt(det(J J^T))` (Yoshikawa 1985), by central differences;
- obstacle clearance, `w = d(q)` the hull distance, `grad d = n^T J_p` with `n` the
  separating normal at the robot's witness point and `J_p` its point Jacobian.

Several tasks: the recursive projection `T_1 + N_1 (T_2 + N_2 (T_3 + ...))`, the
strict task-priority form of Siciliano and Slotine (ICAR 1991) whose lower tasks are
exact when they can be, and the weighted stack of all tasks in one least-squares step
(Toussaint's robotics lecture script):
`dq = -(J^T J + W)^-1 J^T Phi`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planner.errors import InvalidValue
from planner.kinematics.ik import IkSolver, as_target
from planner.kinematics.jacobian import yoshikawa
from planner.kinematics.kinematics import Kinematics
from planner.kinematics.linalg import pseudo_inverse
from planner.model.robot import Robot


def null_space_projector(J: np.ndarray, J_pinv: np.ndarray | None = None) -> np.ndarray:
    """`N = I - J^+ J` (n, n): projects joint motions onto those that leave `J dq` at zero."""
    J = np.atleast_2d(np.asarray(J, dtype=float))
    Jp = pseudo_inverse(J) if J_pinv is None else J_pinv
    return np.eye(J.shape[1]) - Jp @ J


def combine(J: np.ndarray, dx: np.ndarray, h: np.ndarray, beta: float = 1.0) -> np.ndarray:
    """`dq = J^+ dx + beta (I - J^+ J) h`: a primary task, a projected secondary one."""
    Jp = pseudo_inverse(J)
    return Jp @ dx + beta * (h - Jp @ (J @ h))


# -- secondary objectives -----------------------------------------------------------------


class Objective(ABC):
    """A scalar function w(q) to increase by self-motion, with its gradient (dof,)."""

    @abstractmethod
    def value(self, q: np.ndarray) -> float:
        """w(q); larger is better."""

    @abstractmethod
    def gradient(self, q: np.ndarray) -> np.ndarray:
        """dw/dq (dof,)."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class JointLimitObjective(Objective):
    """Liegeois' joint-range cost `w = -1/(2n) sum ((q_i - mid_i) / range_i)^2`; 0 at mid-range.

    Continuous joints have no range and do not count.
    """

    def __init__(self, robot: Robot):
        self.robot = robot
        lower, upper = robot.space.lower, robot.space.upper
        bounded = ~robot.space.continuous
        self._mid = np.where(bounded, 0.5 * (lower + upper), 0.0)
        rng = np.where(bounded, upper - lower, 1.0)
        self._inv_range2 = np.where(bounded, 1.0 / rng**2, 0.0)
        self._n = max(1, int(bounded.sum()))

    def value(self, q: np.ndarray) -> float:
        """The Liegeois cost (<= 0)."""
        d = np.asarray(q) - self._mid
        return float(-0.5 / self._n * np.sum(d * d * self._inv_range2))

    def gradient(self, q: np.ndarray) -> np.ndarray:
        """Points towards mid-range, strongest for the joints of smallest range."""
        return -(np.asarray(q) - self._mid) * self._inv_range2 / self._n


def limit_margin(robot: Robot, q: np.ndarray) -> float:
    """The smallest distance to a joint limit as a fraction of that joint's range (0.5 at mid)."""
    bounded = ~robot.space.continuous
    if not bounded.any():
        return 0.5
    lo, hi = robot.space.lower[bounded], robot.space.upper[bounded]
    qb = np.asarray(q)[bounded]
    return float(np.min(np.minimum(qb - lo, hi - qb) / (hi - lo)))


class ManipulabilityObjective(Objective):
    """Yoshikawa's `w = sqrt(det(J J^T))` of a frame; gradient by central differences."""

    def __init__(
        self, robot: Robot, frame: str | int, *, position_only: bool = False, step: float = 1e-6
    ):
        self.robot = robot
        self.frame = frame
        self.kin = Kinematics(robot)
        self.rows = slice(0, 3) if position_only else slice(0, 6)
        self.step = step  # [rad]

    def value(self, q: np.ndarray) -> float:
        """The manipulability measure at q."""
        return yoshikawa(self.kin.frame_jacobian(q, self.frame)[self.rows])

    def gradient(self, q: np.ndarray) -> np.ndarray:
        """Central differences of `value`, 2 dof Jacobians."""
        q = np.asarray(q, dtype=float)
        g = np.zeros(self.robot.dof)
        for i in range(self.robot.dof):
            dq = np.zeros(self.robot.dof)
            dq[i] = self.step
            g[i] = (self.value(q + dq) - self.value(q - dq)) / (2 * self.step)
        return g


class ClearanceObjective(Objective):
    """The hull distance to the closest obstacle; gradient `n^T J_p` at the robot's witness point.

    Beyond `influence` [m] the value saturates and the gradient is zero, so far obstacles
    do not pull the arm around.
    """

    def __init__(self, robot: Robot, query, *, influence: float = 0.3):
        self.robot = robot
        self.kin = Kinematics(robot)
        self.query = query  # a planner.collision.distance.ClearanceQuery
        self.influence = influence  # [m]

    def value(self, q: np.ndarray) -> float:
        """min(clearance, influence) [m]; `influence` without obstacles."""
        c = self.query.nearest(q)
        return self.influence if c is None else min(c.distance, self.influence)

    def gradient(self, q: np.ndarray) -> np.ndarray:
        """D clearance / dq (dof,), zero beyond the influence distance."""
        c = self.query.nearest(q)
        if c is None or c.distance >= self.influence:
            return np.zeros(self.robot.dof)
        self.kin.update(q)
        return c.normal @ self.kin.joint_point_jacobian(c.joint, c.point_robot)


class WeightedSum(Objective):
    """`w = sum_k weight_k w_k`: several secondary objectives in one null-space motion."""

    def __init__(self, terms: Sequence[tuple[float, Objective]]):
        if not terms:
            raise InvalidValue("objective", "a weighted sum needs at least one term")
        self.terms = list(terms)

    def value(self, q: np.ndarray) -> float:
        """The weighted sum of the values."""
        return float(sum(w * o.value(q) for w, o in self.terms))

    def gradient(self, q: np.ndarray) -> np.ndarray:
        """The weighted sum of the gradients."""
        return sum((w * o.gradient(q) for w, o in self.terms), np.zeros(len(q)))

    def __repr__(self) -> str:
        return f"WeightedSum({self.terms!r})"


# -- several tasks -----------------------------------------------------------------------


@dataclass(frozen=True)
class Task:
    """One task of a stack: Jacobian (m, n) and desired task velocity or error (m,)."""

    J: np.ndarray
    dx: np.ndarray
    precision: float = 1.0  # big-task-vector weight rho_i (C_i = rho_i I)

    def __post_init__(self):
        J = np.atleast_2d(np.asarray(self.J, dtype=float))
        dx = np.atleast_1d(np.asarray(self.dx, dtype=float))
        if dx.shape != (J.shape[0],):
            raise InvalidValue("task", f"J has {J.shape[0]} rows but dx has shape {dx.shape}")
        if not self.precision > 0:
            raise InvalidValue("task", f"precision must be positive, got {self.precision}")
        object.__setattr__(self, "J", J)
        object.__setattr__(self, "dx", dx)


def _check_stack(tasks: Sequence[Task]) -> int:
    if not tasks:
        raise InvalidValue("task stack", "needs at least one task")
    n = tasks[0].J.shape[1]
    for i, t in enumerate(tasks):
        if t.J.shape[1] != n:
            raise InvalidValue(f"task {i}", f"has {t.J.shape[1]} columns, task 0 has {n}")
    return n


def recursive_null_space_step(
    tasks: Sequence[Task], betas: Sequence[float] | None = None
) -> np.ndarray:
    """The recursive projection `T_1 + N_1 (T_2 + N_2 (T_3 + ... N_(k-1) T_k))`.

    `T_i = J_i^+ dx_i`, `N_i = beta_i (I - J_i^+ J_i)`. Task 1 is always met (to first
    order); a lower task is met only where the projections above leave it room.
    """
    n = _check_stack(tasks)
    betas = [1.0] * len(tasks) if betas is None else list(betas)
    if len(betas) != len(tasks):
        raise InvalidValue("betas", f"expected {len(tasks)} values, got {len(betas)}")
    dq = np.zeros(n)
    for t, beta in zip(reversed(tasks), reversed(betas), strict=True):
        Jp = pseudo_inverse(t.J)
        dq = Jp @ t.dx + beta * (dq - Jp @ (t.J @ dq))
    return dq


def task_priority_step(tasks: Sequence[Task]) -> np.ndarray:
    """Strict priorities (Siciliano and Slotine 1991): task i is solved in the null space above it.

    `dq_i = dq_(i-1) + (J_i N^A_(i-1))^+ (dx_i - J_i dq_(i-1))`, `N^A` the projector of the
    stacked Jacobians above; a lower task is exact whenever it does not conflict.
    """
    n = _check_stack(tasks)
    dq = np.zeros(n)
    N = np.eye(n)
    for t in tasks:
        JN = t.J @ N
        JN_pinv = pseudo_inverse(JN, rcond=1e-9, scale=float(np.linalg.norm(t.J, 2)))
        dq = dq + JN_pinv @ (t.dx - t.J @ dq)
        N = N - JN_pinv @ JN
    return dq


def big_task_vector_step(tasks: Sequence[Task], W: np.ndarray | float = 1e-6) -> np.ndarray:
    """The weighted multi-task least-squares step: `dq = -(J^T J + W)^-1 J^T Phi`.

    The stacked-task form of damped least squares (Nakamura, "Advanced Robotics:
    Redundancy and Optimization", 1991; Chiaverini, "Singularity-robust task-priority
    redundancy resolution", IEEE T-RA 1997).

    `Phi` stacks `sqrt(rho_i) (phi_i - x_i*) = -sqrt(rho_i) dx_i` and `J` the weighted
    Jacobians `sqrt(rho_i) J_i`: the minimiser of `|dq|_W^2 + sum_i rho_i |J_i dq - dx_i|^2`.
    """
    n = _check_stack(tasks)
    weights = np.asarray(W, dtype=float)
    W = np.eye(n) * weights if np.isscalar(W) else weights
    if W.shape != (n, n):
        raise InvalidValue("W", f"expected ({n}, {n}), got {W.shape}")
    J = np.vstack([np.sqrt(t.precision) * t.J for t in tasks])
    Phi = np.concatenate([-np.sqrt(t.precision) * t.dx for t in tasks])
    return -np.linalg.solve(J.T @ J + W, J.T @ Phi)


# -- climbing an objective while holding the pose ----------------------------------------------


@dataclass(frozen=True)
class NullSpaceSettings:
    """Knobs of `null_space_ascent`."""

    steps: int = 60  # at most this many accepted or rejected steps
    max_step: float = 0.1  # [rad] largest joint change of the secondary motion per step
    min_step: float = 1e-3  # [rad] stop when the step has shrunk below this
    corrections: int = 6  # Newton iterations back onto the target after each step


@dataclass(frozen=True)
class NullSpaceResult:
    """Where a null-space ascent ended."""

    q: np.ndarray  # (dof,) on the target (within the solver's tolerance) and within limits
    value_before: float
    value_after: float
    steps: int
    error: float  # the primary task's |e| at q


def null_space_ascent(
    solver: IkSolver,
    target,
    q: np.ndarray,
    objective: Objective,
    settings: NullSpaceSettings | None = None,
) -> NullSpaceResult:
    """Increase `objective` by self-motion: `dq = J^+ e + beta N grad w`, then back onto the target.

    A step is kept only if it raises the objective and the error returns below the
    solver's tolerance within limits; otherwise the step length is halved.
    """
    s = settings or NullSpaceSettings()
    lower, upper = solver.robot.space.lower, solver.robot.space.upper
    T = as_target(target, position_only=solver.settings.position_only)

    q = np.asarray(q, dtype=float).copy()
    value = before = objective.value(q)
    step = s.max_step
    steps = 0
    for steps in range(1, s.steps + 1):  # noqa: B007 (the count is reported)
        J = solver.jacobian(q)
        Jp = pseudo_inverse(J)
        g = objective.gradient(q)
        h = g - Jp @ (J @ g)
        peak = np.abs(h).max()
        if peak < 1e-12:
            break
        q_new = np.clip(q + Jp @ solver.error(q, T) + (step / peak) * h, lower, upper)
        corrected = solver.correct(q_new, T, s.corrections)
        v_new = -np.inf if corrected is None else objective.value(corrected)
        if corrected is not None and v_new > value:
            q, value = corrected, v_new
            step = min(s.max_step, 2 * step)
        else:
            step /= 2
            if step < s.min_step:
                break
    return NullSpaceResult(q, before, value, steps, float(np.linalg.norm(solver.error(q, T))))


__all__ = [
    "ClearanceObjective",
    "JointLimitObjective",
    "ManipulabilityObjective",
    "NullSpaceResult",
    "NullSpaceSettings",
    "Objective",
    "Task",
    "WeightedSum",
    "big_task_vector_step",
    "combine",
    "limit_margin",
    "null_space_ascent",
    "null_space_projector",
    "recursive_null_space_step",
    "task_priority_step",
]
