"""Keep one axis of a frame along a world direction: exactly, or within a cone."""

from __future__ import annotations

import math

import numpy as np

from planner.constraints.base import Constraint, perpendicular_basis, unit
from planner.constraints.regions import BallRegion, Equality
from planner.errors import InvalidValue
from planner.kinematics.kinematics import Kinematics
from planner.model.robot import Robot
from planner.model.spatial import skew


class AxisConstraint(Constraint):
    """The unit axis `a` of `frame` (frame coordinates) stays within `angle` of world `d`.

    With `z = R_frame a` the axis in world coordinates, `c = d . z = cos(theta)` and
    `(e1, e2, d)` an orthonormal basis, the error is the tilt as a rotation vector in the
    plane perpendicular to `d`:

        e = f(c) (e1 . z, e2 . z),   f(c) = theta / sin(theta) = acos(c) / sqrt(1 - c^2),

    so `|e| = theta` exactly: the region is the ball `|e| <= angle` (a cone; `angle = 0`
    is the equality), the residual is the angle beyond the cone [rad], and Newton's
    method converges from anywhere but the flipped axis `z = -d` (where f is singular).
    Jacobian, with `dz = w x z`, `w = J_w dq`, `u_i = e_i . z` and
    `f'(c) = (c f - 1) / (1 - c^2)` (-1/3 at c = 1):

        de_i = (f (z x e_i)^T + u_i f'(c) (z x d)^T) J_w.
    """

    def __init__(
        self,
        robot: Robot,
        frame: str | int,
        axis,
        direction,
        *,
        angle: float = 0.0,  # [rad] half-angle of the cone
        tolerance: float = 1e-3,  # [rad]
        name: str = "",
    ):
        super().__init__(robot, tolerance=tolerance, name=name or "axis")
        self.frame_id = self._frame(frame)
        self.axis = unit(axis, f"{self.name} axis")
        self.direction = unit(direction, f"{self.name} direction")
        if not (np.isfinite(angle) and 0 <= angle < np.pi / 2):
            raise InvalidValue(f"{self.name} angle", f"must be in [0, pi/2) rad, got {angle!r}")
        self.angle = float(angle)
        self.e1, self.e2 = perpendicular_basis(self.direction)
        self._P = np.array([self.e1, self.e2])  # (2, 3)
        self._DP = np.array([self.direction, self.e1, self.e2])  # (3, 3): d . z, then P z
        # z x v = -[v]x z: the cross products of the Jacobian as matrix products
        self._K = -np.vstack([skew(self.e1), skew(self.e2)])  # (6, 3)
        self._Kd = -skew(self.direction)
        self.dim = 2
        self.region = Equality(2) if angle == 0 else BallRegion(2, self.angle)

    def __repr__(self) -> str:
        return (
            f"AxisConstraint(frame={self._frame_name(self.frame_id)!r}, axis={self.axis.tolist()}, "
            f"direction={self.direction.tolist()}, angle={self.angle:g})"
        )

    def axis_angle(self, q: np.ndarray) -> float:
        """The angle [rad] between the frame's axis and the direction at q."""
        self.kinematics.update(q)
        z = self.kinematics.placement(self.frame_id).rotation @ self.axis
        return float(np.arccos(np.clip(z @ self.direction, -1.0, 1.0)))

    @staticmethod
    def _f(c: float) -> tuple[float, float]:
        """f(c) = acos(c) / sqrt(1 - c^2) and f'(c); series near c = 1, clamped near -1."""
        u = 1.0 - c
        if u < 1e-6:  # theta ~ sqrt(2u): f = 1 + u/3 + 2u^2/15, f' = -(1/3 + 4u/15)
            return 1.0 + u / 3.0 + 2.0 * u * u / 15.0, -(1.0 / 3.0 + 4.0 * u / 15.0)
        c = max(c, -1.0 + 1e-9)
        s2 = 1.0 - c * c
        f = math.acos(c) / math.sqrt(s2)
        return f, (c * f - 1.0) / s2

    def error(self, kin: Kinematics) -> np.ndarray:
        """The tilt rotation vector (2,); its norm is the angle [rad]."""
        w = self._DP.dot(kin.placement(self.frame_id).rotation.dot(self.axis))
        f, _ = self._f(float(w[0]))
        return f * w[1:]

    def jacobian(self, kin: Kinematics) -> np.ndarray:
        """(2, nv)."""
        z = kin.placement(self.frame_id).rotation.dot(self.axis)
        f, df = self._f(float(self.direction.dot(z)))
        rows = f * self._K.dot(z).reshape(2, 3) + np.outer(df * self._P.dot(z), self._Kd.dot(z))
        return rows.dot(kin.jacobian(self.frame_id)[3:])
