"""A user-defined constraint: any Python function of q with its Jacobian."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from planner.constraints.base import Constraint
from planner.constraints.regions import Equality, Region
from planner.errors import InvalidValue
from planner.kinematics.kinematics import Kinematics
from planner.model.robot import Robot


class FunctionConstraint(Constraint):
    """`function(q) -> (k,)` with `jacobian(q) -> (k, nv)`, in a region (default `e = 0`).

    The functions receive the planning vector q (dof,). They must not raise and should
    be cheap: the planner calls them thousands of times.
    """

    def __init__(
        self,
        robot: Robot,
        function: Callable[[np.ndarray], np.ndarray],
        jacobian: Callable[[np.ndarray], np.ndarray],
        dim: int,
        *,
        region: Region | None = None,
        tolerance: float = 1e-3,
        name: str = "",
    ):
        super().__init__(robot, tolerance=tolerance, name=name or "function")
        if not callable(function) or not callable(jacobian):
            raise InvalidValue(self.name, "function and jacobian must be callables")
        if int(dim) < 1:
            raise InvalidValue(self.name, f"dim must be >= 1, got {dim}")
        self.dim = int(dim)
        self.region = region if region is not None else Equality(self.dim)
        if self.region.dim != self.dim:
            raise InvalidValue(self.name, f"region has {self.region.dim} rows, dim is {self.dim}")
        self._function = function
        self._jacobian = jacobian

    def __repr__(self) -> str:
        return f"FunctionConstraint({self.name!r}, dim={self.dim}, region={self.region!r})"

    def error(self, kin: Kinematics) -> np.ndarray:
        """The user's error (k,) at q."""
        e = np.asarray(self._function(kin.q), dtype=float).reshape(-1)
        if e.shape != (self.dim,):
            raise InvalidValue(
                self.name, f"function returned shape {e.shape}, expected ({self.dim},)"
            )
        return e

    def jacobian(self, kin: Kinematics) -> np.ndarray:
        """The user's Jacobian (k, nv) at q."""
        J = np.asarray(self._jacobian(kin.q), dtype=float)
        if J.shape != (self.dim, self.robot.dof):
            raise InvalidValue(
                self.name,
                f"jacobian returned shape {J.shape}, expected ({self.dim}, {self.robot.dof})",
            )
        return J
