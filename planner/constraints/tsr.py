"""A Task Space Region (Berenson, Srinivasa and Kuffner 2011): a frame's pose inside 6-D bounds."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from planner.constraints._point import frame_point, frame_point_jacobian
from planner.constraints.base import Constraint, transform
from planner.constraints.regions import BoxRegion, Equality
from planner.errors import InvalidValue
from planner.kinematics.kinematics import Kinematics
from planner.model.robot import Robot

_WORLD = pin.ReferenceFrame.WORLD


class TsrConstraint(Constraint):
    """The pose of `frame` lies in a Task Space Region `(T0_w, Tw_e, Bw)`.

    Berenson, Srinivasa and Kuffner, "Task Space Regions: A framework for pose-constrained
    manipulation planning", IJRR 30(12), 2011. `T0_w` places the region's frame w in the
    world, `Tw_e` is the end-effector's offset in w, `Bw` (6, 2) bounds the displacement
    `[x, y, z, roll, pitch, yaw]` of w. The displacement of a configuration is

        T_disp = T0_w^-1 T0_e(q) Tw_e^-1,    e = [p_disp; rpy(R_disp)],

    (rpy: `R = Rz(yaw) Ry(pitch) Rx(roll)`), and the region is the box `Bw`, so a pose
    inside the bounds has residual 0 (the paper's distance to the TSR). Rotation rows
    with a full turn of freedom (`hi - lo >= 2 pi`) are dropped: they constrain nothing
    and their angle wraps. Jacobian: `R0w^T J_p` for the position of the point `Tw_e^-1`
    fixed to the frame; `E(rpy)^-1 R0w^T J_w` for the angles, `E` the rpy-rate map.
    """

    def __init__(
        self,
        robot: Robot,
        frame: str | int,
        T0_w,
        Tw_e,
        Bw,
        *,
        tolerance: float = 1e-3,  # [m] and [rad]
        name: str = "",
    ):
        super().__init__(robot, tolerance=tolerance, name=name or "tsr")
        self.frame_id = self._frame(frame)
        self.T0_w = transform(T0_w, f"{self.name} T0_w")
        self.Tw_e = transform(Tw_e, f"{self.name} Tw_e")
        B = np.asarray(Bw, dtype=float)
        if B.shape != (6, 2) or np.any(B[:, 0] > B[:, 1]) or np.any(np.isnan(B)):
            raise InvalidValue(f"{self.name} Bw", f"expected (6, 2) [lower, upper] rows, got {B!r}")
        self.Bw = B
        T_ew = np.linalg.inv(self.Tw_e)
        self._offset = T_ew[:3, 3].copy()  # the point of the frame that w's origin tracks
        self._R_ew = T_ew[:3, :3].copy()
        self._R_0w = self.T0_w[:3, :3].copy()
        self._p_0w = self.T0_w[:3, 3].copy()
        full_turn = (B[:, 1] - B[:, 0]) >= 2 * np.pi - 1e-9
        full_turn[:3] = False
        self.rows = np.flatnonzero(~full_turn)
        self.dim = len(self.rows)
        lo, hi = B[self.rows, 0], B[self.rows, 1]
        self.region = Equality(self.dim) if np.all(lo == hi) and not lo.any() else BoxRegion(lo, hi)

    def __repr__(self) -> str:
        return (
            f"TsrConstraint(frame={self._frame_name(self.frame_id)!r}, "
            f"Bw={self.Bw.tolist()}, rows={self.rows.tolist()})"
        )

    def displacement(self, kin: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        """(p_disp (3,), R_disp (3, 3)) of the current configuration."""
        p_e = frame_point(kin, self.frame_id, self._offset)
        p = self._R_0w.T @ (p_e - self._p_0w)
        R = self._R_0w.T @ kin.placement(self.frame_id).rotation @ self._R_ew
        return p, R

    def error(self, kin: Kinematics) -> np.ndarray:
        """[x, y, z, roll, pitch, yaw] of the displacement, kept rows."""
        p, R = self.displacement(kin)
        return np.concatenate([p, pin.rpy.matrixToRpy(R)])[self.rows]

    def jacobian(self, kin: Kinematics) -> np.ndarray:
        """(dim, nv)."""
        _, R = self.displacement(kin)
        Jp = self._R_0w.T @ frame_point_jacobian(kin, self.frame_id, self._offset)
        Jw = self._R_0w.T @ kin.jacobian(self.frame_id)[3:]
        rpy = pin.rpy.matrixToRpy(R)
        Jr = pin.rpy.computeRpyJacobianInverse(rpy, _WORLD) @ Jw
        return np.vstack([Jp, Jr])[self.rows]
