"""The task-space constraint base class and the kinematics cache its subclasses share.

A constraint is an error `e(q)` (k,) with an analytic Jacobian `de/dq` (k, nv) and a
region the error must lie in (`planner.constraints.regions`). Like pink's tasks, a
concrete constraint implements two methods, here on a `Kinematics` object that holds one
forward-kinematics pass: `error(kin)` and `jacobian(kin)`. The public
`compute_error(q)` / `compute_jacobian(q)` run FK once; a `StackedConstraint` shares one
`Kinematics` between its members, so a stack costs one FK per call, not one per member.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from planner.constraints.regions import Region
from planner.errors import InvalidValue
from planner.kinematics.kinematics import Kinematics
from planner.model.robot import Robot


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A x b for 3-vectors (np.cross costs ~50 us a call; this ~1 us)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def vector3(v, what: str) -> np.ndarray:
    """A finite 3-vector (a copy) from user input; raise on a wrong shape."""
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise InvalidValue(what, f"expected 3 finite numbers, got {v!r}")
    return a.copy()


def rotation_matrix(R, what: str) -> np.ndarray:
    """A rotation matrix (3, 3) (a copy) from a (3, 3) rotation or a (4, 4) transform."""
    R = np.asarray(R, dtype=float)
    if R.shape == (4, 4):
        R = R[:3, :3]
    if R.shape != (3, 3) or np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
        raise InvalidValue(what, "expected a rotation matrix (3, 3) or a transform (4, 4)")
    return R.copy()


def transform(T, what: str) -> np.ndarray:
    """A rigid transform (4, 4) (a copy); raise if it is not one."""
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)) or np.abs(T[3] - [0, 0, 0, 1]).max() > 1e-9:
        raise InvalidValue(what, "expected a rigid transform (4, 4)")
    rotation_matrix(T, what)
    return T.copy()


def unit(v, what: str) -> np.ndarray:
    """A unit 3-vector from user input; raise on a wrong shape or a zero vector."""
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise InvalidValue(what, f"expected 3 finite numbers, got {v!r}")
    n = np.linalg.norm(a)
    if n < 1e-9:
        raise InvalidValue(what, "must not be the zero vector")
    return a / n


def perpendicular_basis(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (3,) that complete unit `d` to a right-handed orthonormal basis."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = cross(d, helper)
    e1 /= np.linalg.norm(e1)
    return e1, cross(d, e1)


class Constraint(ABC):
    """A task-space constraint: error `e(q)` (k,), Jacobian (k, nv), a region for `e`.

    `tolerance` [m or rad] is how far outside its region `e(q)` may be anywhere along a
    returned path (densely interpolated). Subclasses set `dim`, `region` and implement
    `error` and `jacobian` on a `Kinematics` already updated for q.
    """

    dim: int
    region: Region

    def __init__(self, robot: Robot, *, tolerance: float = 1e-3, name: str = ""):
        if not (np.isfinite(tolerance) and tolerance > 0):
            raise InvalidValue("constraint tolerance", f"must be positive, got {tolerance!r}")
        self.robot = robot
        self.tolerance = float(tolerance)
        self.name = name or type(self).__name__
        self.kinematics = Kinematics(robot)

    @abstractmethod
    def error(self, kin: Kinematics) -> np.ndarray:
        """e(q) (k,) from a `Kinematics` updated for q."""

    @abstractmethod
    def jacobian(self, kin: Kinematics) -> np.ndarray:
        """de/dq (k, nv) from a `Kinematics` updated for q with Jacobians."""

    def compute_error(self, q: np.ndarray) -> np.ndarray:
        """The error e(q) (k,) at configuration q (dof,)."""
        self.kinematics.update(q)
        return self.error(self.kinematics)

    def compute_jacobian(self, q: np.ndarray) -> np.ndarray:
        """The Jacobian de/dq (k, nv) at configuration q (dof,)."""
        self.kinematics.update(q)
        return self.jacobian(self.kinematics)

    @property
    def blocks(self) -> list[tuple[slice, Region, Constraint]]:
        """(rows, region, constraint) of every member; one block for a single constraint."""
        return [(slice(0, self.dim), self.region, self)]

    def residual(self, q: np.ndarray) -> float:
        """Distance [m or rad] from e(q) to the region (the largest over blocks); 0 if satisfied."""
        return float(self.residuals(q).max())

    def residuals(self, q: np.ndarray) -> np.ndarray:
        """Distance from each block's error to its region (one value for a single constraint)."""
        e = self.compute_error(q)
        return np.array([r.distance(e[rows]) for rows, r, _ in self.blocks])

    def residuals_along(self, Q: np.ndarray) -> np.ndarray:
        """Residual of every block at every configuration: (N, blocks) for Q (N, dof)."""
        E = np.array([self.compute_error(q) for q in Q])
        return np.column_stack([r.distances(E[:, rows]) for rows, r, _ in self.blocks])

    @property
    def tolerances(self) -> np.ndarray:
        """Tolerance of every block."""
        return np.array([c.tolerance for _, _, c in self.blocks])

    def use_kinematics(self, kin: Kinematics) -> None:
        """Share `kin` (a stack gives all its members one)."""
        if kin.robot is not self.robot:
            raise InvalidValue(self.name, "constraints of one stack must share one robot")
        self.kinematics = kin

    def _frame(self, frame: str | int) -> int:
        return frame if isinstance(frame, int) else self.robot.frame_id(frame)

    def _frame_name(self, fid: int) -> str:
        return self.robot.model.frames[fid].name


__all__ = [
    "Constraint",
    "Kinematics",
    "cross",
    "perpendicular_basis",
    "rotation_matrix",
    "transform",
    "unit",
    "vector3",
]
