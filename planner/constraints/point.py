"""Hold a point of a frame fixed in the world, or inside a box or a ball."""

from __future__ import annotations

import numpy as np

from planner.constraints._point import frame_point, frame_point_jacobian
from planner.constraints.base import Constraint, rotation_matrix, vector3
from planner.constraints.regions import BallRegion, BoxRegion, Equality, Region
from planner.errors import InvalidValue
from planner.kinematics.kinematics import Kinematics
from planner.model.robot import Robot


class PointConstraint(Constraint):
    """The point `offset` of `frame` stays at `target` (world), or in a region around it.

    Error `e = R_region^T (p(q) - target)` (3,) [m]: the point's displacement in the
    region's axes (identity by default). Region: the equality (a point held fixed), a
    box `lower <= e <= upper` (MoveIt's box `constraint_region`), or a ball of `radius`.
    Jacobian `R_region^T J_p`.
    """

    def __init__(
        self,
        robot: Robot,
        frame: str | int,
        target,
        *,
        offset=(0.0, 0.0, 0.0),  # [m] frame coordinates
        lower=None,  # [m] (3,) box bounds in the region's axes
        upper=None,
        radius: float | None = None,  # [m] ball region
        R_world_region=None,  # (3, 3) axes of the box
        tolerance: float = 1e-3,  # [m]
        name: str = "",
    ):
        super().__init__(robot, tolerance=tolerance, name=name or "point")
        self.frame_id = self._frame(frame)
        self.set_target(target)
        self.offset = vector3(offset, f"{self.name} offset")
        self.R_region = (
            np.eye(3) if R_world_region is None else rotation_matrix(R_world_region, self.name)
        )
        region: Region
        if radius is not None and (lower is not None or upper is not None):
            raise InvalidValue(self.name, "give either box bounds or a radius, not both")
        if radius is not None:
            region = BallRegion(3, float(radius))
        elif lower is not None or upper is not None:
            lo = vector3(lower if lower is not None else (0, 0, 0), f"{self.name} lower")
            hi = vector3(upper if upper is not None else (0, 0, 0), f"{self.name} upper")
            region = BoxRegion(lo, hi)
        else:
            region = Equality(3)
        self.dim = 3
        self.region = region

    def __repr__(self) -> str:
        return (
            f"PointConstraint(frame={self._frame_name(self.frame_id)!r}, "
            f"target={self.target.tolist()}, region={self.region!r})"
        )

    def set_target(self, target) -> None:
        """Move the target (a copy is stored)."""
        self.target = vector3(target, f"{self.name} target")

    def error(self, kin: Kinematics) -> np.ndarray:
        """Displacement from the target in the region's axes (3,)."""
        return self.R_region.T @ (frame_point(kin, self.frame_id, self.offset) - self.target)

    def jacobian(self, kin: Kinematics) -> np.ndarray:
        """(3, nv)."""
        return self.R_region.T @ frame_point_jacobian(kin, self.frame_id, self.offset)
