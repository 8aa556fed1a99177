"""Hold the pose of one frame relative to another: two arms carrying one object."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from planner.constraints.base import Constraint, transform
from planner.constraints.regions import BoxRegion, Equality
from planner.errors import InvalidValue
from planner.kinematics.kinematics import Kinematics
from planner.model.robot import Robot
from planner.model.spatial import se3


class RelativePoseConstraint(Constraint):
    """`T_a^-1 T_b` stays at `T_a_b` (frames a and b of one robot, e.g. both grippers).

    Error `e = log6(T_a_b^-1 T_a^-1 T_b)` (6,), [v; w] in frame b's axes, [m] and [rad].
    With `T_err` perturbed on both sides, `T_a -> T_a exp(nu_a)` and `T_b -> T_b exp(nu_b)`
    (local twists, `nu = J_local dq`):

        de = Jlog6(T_err) (J_b - Ad(T_b^-1 T_a) J_a) dq.

    `tolerances` (6,) allow a box around the target (0: exact).
    """

    def __init__(
        self,
        robot: Robot,
        frame_a: str | int,
        frame_b: str | int,
        T_a_b,
        *,
        tolerances: npt.ArrayLike = (0.0,) * 6,  # [m, m, m, rad, rad, rad]
        tolerance: float = 1e-3,
        name: str = "",
    ):
        super().__init__(robot, tolerance=tolerance, name=name or "relative_pose")
        self.frame_a = self._frame(frame_a)
        self.frame_b = self._frame(frame_b)
        if self.frame_a == self.frame_b:
            raise InvalidValue(self.name, "frame_a and frame_b must differ")
        self.T_target = se3(transform(T_a_b, f"{self.name} T_a_b"))
        self._T_target_inv = self.T_target.inverse()
        tol = np.asarray(tolerances, dtype=float).reshape(-1)
        if tol.shape != (6,) or np.any(tol < 0):
            raise InvalidValue(f"{self.name} tolerances", f"expected 6 values >= 0, got {tol}")
        self.dim = 6
        self.region = Equality(6) if not tol.any() else BoxRegion(-tol, tol)

    @classmethod
    def at(
        cls, robot: Robot, q: np.ndarray, frame_a: str | int, frame_b: str | int, **kwargs
    ) -> RelativePoseConstraint:
        """The constraint that keeps the relative pose the two frames have at configuration q."""
        kin = Kinematics(robot)
        Ta = kin.frame_pose(q, frame_a)
        Tb = kin.frame_pose(q, frame_b)
        return cls(robot, frame_a, frame_b, np.linalg.inv(Ta) @ Tb, **kwargs)

    def __repr__(self) -> str:
        return (
            f"RelativePoseConstraint(frame_a={self._frame_name(self.frame_a)!r}, "
            f"frame_b={self._frame_name(self.frame_b)!r}, region={self.region!r})"
        )

    def _error_transform(self, kin: Kinematics) -> tuple[pin.SE3, pin.SE3]:
        Ta, Tb = kin.placement(self.frame_a), kin.placement(self.frame_b)
        T_ab = Ta.actInv(Tb)
        return self._T_target_inv * T_ab, T_ab

    def error(self, kin: Kinematics) -> np.ndarray:
        """log6 of the relative-pose error (6,)."""
        T_err, _ = self._error_transform(kin)
        return pin.log6(T_err).vector

    def jacobian(self, kin: Kinematics) -> np.ndarray:
        """(6, nv)."""
        T_err, T_ab = self._error_transform(kin)
        Ja = _local(kin, self.frame_a)
        Jb = _local(kin, self.frame_b)
        return pin.Jlog6(T_err) @ (Jb - T_ab.inverse().action @ Ja)


def _local(kin: Kinematics, fid: int) -> np.ndarray:
    """Frame Jacobian in the frame's own axes (6, nv)."""
    J = kin.jacobian(fid)
    R = kin.placement(fid).rotation
    return np.vstack([R.T @ J[:3], R.T @ J[3:]])
