"""Keep a point of a frame on a plane (or within a slab along its normal)."""

from __future__ import annotations

import numpy as np

from planner.constraints._point import frame_point, frame_point_jacobian
from planner.constraints.base import Constraint, unit, vector3
from planner.constraints.regions import BoxRegion, Equality
from planner.kinematics.kinematics import Kinematics
from planner.model.robot import Robot


class PlaneConstraint(Constraint):
    """The point `offset` of `frame` stays on the plane through `point` with normal `n`.

    Error `e = n . (p(q) - point)` (1,) [m], Jacobian `n^T J_p`. With `bounds=(lo, hi)`
    the point may be anywhere in the slab `lo <= e <= hi` (e.g. 0 to 5 cm above a table).
    """

    def __init__(
        self,
        robot: Robot,
        frame: str | int,
        point,
        normal,
        *,
        offset=(0.0, 0.0, 0.0),  # [m] the constrained point, frame coordinates
        bounds: tuple[float, float] = (0.0, 0.0),  # [m] along the normal
        tolerance: float = 1e-3,  # [m]
        name: str = "",
    ):
        super().__init__(robot, tolerance=tolerance, name=name or "plane")
        self.frame_id = self._frame(frame)
        self.point = vector3(point, f"{self.name} point")
        self.normal = unit(normal, f"{self.name} normal")
        self.offset = vector3(offset, f"{self.name} offset")
        lo, hi = (float(b) for b in bounds)
        self.dim = 1
        self.region = Equality(1) if lo == hi == 0 else BoxRegion(np.array([lo]), np.array([hi]))

    def __repr__(self) -> str:
        return (
            f"PlaneConstraint(frame={self._frame_name(self.frame_id)!r}, "
            f"point={self.point.tolist()}, "
            f"normal={self.normal.tolist()}, region={self.region!r})"
        )

    def error(self, kin: Kinematics) -> np.ndarray:
        """Signed distance [m] of the point from the plane (1,)."""
        return np.array([self.normal @ (frame_point(kin, self.frame_id, self.offset) - self.point)])

    def jacobian(self, kin: Kinematics) -> np.ndarray:
        """(1, nv)."""
        return (self.normal @ frame_point_jacobian(kin, self.frame_id, self.offset))[None, :]
