"""Keep a point of a frame on a line (or within a tube around it)."""

from __future__ import annotations

import numpy as np

from planner.constraints._point import frame_point, frame_point_jacobian
from planner.constraints.base import Constraint, perpendicular_basis, unit, vector3
from planner.constraints.regions import BallRegion, Equality
from planner.kinematics.kinematics import Kinematics
from planner.model.robot import Robot


class LineConstraint(Constraint):
    """The point `offset` of `frame` stays on the line through `point` along `direction`.

    Error: the point's offset from the line in a basis `(e1, e2)` perpendicular to it,
    `e = [e1 . (p - point), e2 . (p - point)]` (2,) [m]; Jacobian `[e1^T; e2^T] J_p`.
    `radius > 0` allows a tube of that radius around the line.
    """

    def __init__(
        self,
        robot: Robot,
        frame: str | int,
        point,
        direction,
        *,
        offset=(0.0, 0.0, 0.0),  # [m] frame coordinates
        radius: float = 0.0,  # [m]
        tolerance: float = 1e-3,  # [m]
        name: str = "",
    ):
        super().__init__(robot, tolerance=tolerance, name=name or "line")
        self.frame_id = self._frame(frame)
        self.point = vector3(point, f"{self.name} point")
        self.direction = unit(direction, f"{self.name} direction")
        self.offset = vector3(offset, f"{self.name} offset")
        self.basis = np.array(perpendicular_basis(self.direction))  # (2, 3)
        self.dim = 2
        self.region = Equality(2) if radius <= 0 else BallRegion(2, float(radius))

    def __repr__(self) -> str:
        return (
            f"LineConstraint(frame={self._frame_name(self.frame_id)!r}, "
            f"point={self.point.tolist()}, "
            f"direction={self.direction.tolist()}, region={self.region!r})"
        )

    def error(self, kin: Kinematics) -> np.ndarray:
        """Offset of the point from the line, perpendicular components (2,)."""
        return self.basis @ (frame_point(kin, self.frame_id, self.offset) - self.point)

    def jacobian(self, kin: Kinematics) -> np.ndarray:
        """(2, nv)."""
        return self.basis @ frame_point_jacobian(kin, self.frame_id, self.offset)
