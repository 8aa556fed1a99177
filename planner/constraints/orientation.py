"""Hold a frame's orientation: exactly, or within absolute per-axis tolerances (MoveIt's form)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from planner.constraints.base import Constraint, rotation_matrix
from planner.constraints.regions import BoxRegion, Equality
from planner.errors import InvalidValue
from planner.kinematics.kinematics import Kinematics
from planner.model.robot import Robot

PARAMETERIZATIONS = ("rotation_vector", "xyz_euler")


def xyz_euler(R: np.ndarray) -> np.ndarray:
    """Angles (a, b, c) with `R = Rx(a) Ry(b) Rz(c)` (intrinsic X-Y-Z, b in [-pi/2, pi/2])."""
    b = np.arcsin(np.clip(R[0, 2], -1.0, 1.0))
    a = np.arctan2(-R[1, 2], R[2, 2])
    c = np.arctan2(-R[0, 1], R[0, 0])
    return np.array([a, b, c])


def xyz_euler_rate_inverse(angles: np.ndarray) -> np.ndarray:
    """E^-1 (3, 3): XYZ Euler-angle rates from the angular velocity in the rotated frame.

    For `R = Rx(a) Ry(b) Rz(c)`, `R^T dR = [w]x` with `w = E (da, db, dc)`,
    `E = [Rz(c)^T Ry(b)^T e_x, Rz(c)^T e_y, e_z]`; singular at b = +-pi/2.
    """
    _, b, c = angles
    cb, sb, cc, sc = np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    E = np.array([[cb * cc, sc, 0.0], [-cb * sc, cc, 0.0], [sb, 0.0, 1.0]])
    return np.linalg.inv(E)


class OrientationConstraint(Constraint):
    """The orientation of `frame` stays at `R_world_target`, or within per-axis tolerances.

    Error: the rotation from the target to the frame, `R_err = R_target^T R_frame`, as a
    rotation vector `log3(R_err)` (default) or as XYZ Euler angles (MoveIt's default
    parameterization of `OrientationConstraint`). With all `axis_tolerances` zero the
    region is the equality `e = 0` (an orientation lock); otherwise each row lies in
    `[-tol_i, tol_i]` (MoveIt's absolute axis tolerances); an axis with a tolerance of
    (about) pi or more is free and its row is dropped.

    Jacobian (right perturbation, `w_local = R^T w_world`):
    rotation vector `Jlog3(R_err) R^T J_w`, Euler angles `E^-1 R^T J_w`.
    """

    def __init__(
        self,
        robot: Robot,
        frame: str | int,
        R_world_target,
        *,
        axis_tolerances: npt.ArrayLike = (0.0, 0.0, 0.0),  # [rad]
        parameterization: str = "rotation_vector",
        tolerance: float = 1e-3,  # [rad]
        name: str = "",
    ):
        super().__init__(robot, tolerance=tolerance, name=name or "orientation")
        self.frame_id = self._frame(frame)
        self.set_target(R_world_target)
        if parameterization not in PARAMETERIZATIONS:
            raise InvalidValue(
                f"{self.name} parameterization",
                f"'{parameterization}' is not one of {', '.join(PARAMETERIZATIONS)}",
            )
        self.parameterization = parameterization
        tol = np.asarray(axis_tolerances, dtype=float).reshape(-1)
        if tol.shape != (3,) or np.any(tol < 0) or not np.all(np.isfinite(tol)):
            raise InvalidValue(f"{self.name} axis_tolerances", f"expected 3 values >= 0, got {tol}")
        self.axis_tolerances = tol
        # an axis free by (almost) a half turn either way constrains nothing, and its angle wraps
        self.rows = np.flatnonzero(tol < np.pi - 0.01)
        if not self.rows.size:
            raise InvalidValue(self.name, "every axis tolerance is >= pi: nothing is constrained")
        self.dim = len(self.rows)
        t = tol[self.rows]
        self.region = Equality(self.dim) if not np.any(t > 0) else BoxRegion(-t, t)

    def __repr__(self) -> str:
        return (
            f"OrientationConstraint(frame={self._frame_name(self.frame_id)!r}, "
            f"axis_tolerances={self.axis_tolerances.tolist()}, "
            f"parameterization={self.parameterization!r})"
        )

    def set_target(self, R_world_target) -> None:
        """Change the target orientation (a copy is stored)."""
        self.R_target = rotation_matrix(R_world_target, f"{self.name} target")

    def error(self, kin: Kinematics) -> np.ndarray:
        """Rotation vector or XYZ Euler angles of `R_target^T R_frame` (3,)."""
        R_err = self.R_target.T @ kin.placement(self.frame_id).rotation
        if self.parameterization == "rotation_vector":
            return pin.log3(R_err)[self.rows]
        return xyz_euler(R_err)[self.rows]

    def jacobian(self, kin: Kinematics) -> np.ndarray:
        """(3, nv)."""
        R = kin.placement(self.frame_id).rotation
        R_err = self.R_target.T @ R
        Jw_local = R.T @ kin.jacobian(self.frame_id)[3:]
        if self.parameterization == "rotation_vector":
            return (pin.Jlog3(R_err) @ Jw_local)[self.rows]
        return (xyz_euler_rate_inverse(xyz_euler(R_err)) @ Jw_local)[self.rows]
