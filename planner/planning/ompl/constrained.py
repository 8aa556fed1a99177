"""OMPL's constrained state spaces over a constraint manifold (Projected, Atlas, TangentBundle).

Kingston, Moll and Kavraki, "Exploring implicit spaces for constrained sampling-based
planning", IJRR 2019. The constraint is a Python `ob.Constraint` whose function and
Jacobian come from `planner.planning.manifold.Manifold` and whose `project()` is our damped
Newton projection; like every callback here, none of them raises into OMPL.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import ompl.base as ob
import ompl.geometric as og

from planner.planning.ompl.callbacks import Callbacks, validity_function
from planner.planning.ompl.setup import OmplSetup
from planner.planning.ompl.spaces import real_vector_space
from planner.planning.settings import Space


def _released(*args: object) -> bool:
    raise RuntimeError("a released constraint was called")


def chart_radius(manifold_dim: int, rho: float | None = None) -> float:
    """Atlas and TangentBundle chart radius `rho`: the given one, or 0.2 x the manifold's dimension.

    Measured (scripts/bench_constrained.py): larger charts for larger manifolds; OMPL's
    default (5 delta) stalls on the 7-dimensional cone manifold. Kept in [0.4, 1.5].
    """
    return float(rho) if rho else float(np.clip(0.2 * manifold_dim, 0.4, 1.5))


class OmplConstraint(ob.Constraint):
    """A manifold `F(x) = 0` as an OMPL constraint; `project()` is ours."""

    def __init__(
        self,
        manifold,
        project: Callable[[np.ndarray], bool],
        callbacks: Callbacks,
        tolerance: float,
    ):
        super().__init__(manifold.ambient_dim, manifold.k, tolerance)
        self._function: Callable[..., object] = manifold.function
        self._jacobian: Callable[..., object] = manifold.jacobian
        self._project: Callable[[np.ndarray], object] = project
        self._callbacks: Callbacks | None = callbacks
        self.setMaxIterations(50)

    def function(self, x, out) -> None:
        """F(x), in place (x and out arrive as numpy arrays)."""
        try:
            self._function(x, out)
        except BaseException as e:  # noqa: BLE001 - must not propagate into OMPL
            self._fail(e)
            out[:] = 1e6

    def jacobian(self, x, out) -> None:
        """dF/dx, in place."""
        try:
            self._jacobian(x, out)
        except BaseException as e:  # noqa: BLE001
            self._fail(e)
            out[:] = 0.0

    def project(self, x) -> bool:
        """Project x in place (damped Newton, then the optional null-space step)."""
        try:
            return bool(self._project(x))
        except BaseException as e:  # noqa: BLE001
            self._fail(e)
            return False

    def _fail(self, e: BaseException) -> None:
        """Hand an exception raised in a callback to the plan (dropped once released)."""
        if self._callbacks is not None:
            self._callbacks.fail(e)

    def release(self) -> None:
        """Cut the links back to Python (a later call from OMPL raises, and is dropped)."""
        self._function = self._jacobian = self._project = _released
        self._callbacks = None


class ConstrainedSetup(OmplSetup):
    """A constrained space on the manifold's ambient space, solved with one planner.

    `is_valid(x)` takes the ambient vector `x` (N,) = [q; slacks]. Atlas and
    TangentBundle charts are sized from the manifold's dimension (`rho`).
    """

    def __init__(
        self,
        manifold,
        project: Callable[[np.ndarray], bool],
        is_valid: Callable[[np.ndarray], bool],
        *,
        space: Space,
        tolerance: float,
        delta: float,
        lambda_: float,
        rho: float | None = None,
        epsilon: float = 0.05,
        exploration: float | None = None,
    ):
        callbacks = Callbacks()
        self.N = manifold.ambient_dim
        self.space = space
        constraint = OmplConstraint(manifold, project, callbacks, tolerance)
        rv = real_vector_space(manifold.lower, manifold.upper)
        if space is Space.PROJECTED:
            css = ob.ProjectedStateSpace(rv, constraint)
            si = ob.ConstrainedSpaceInformation(css)
        elif space is Space.ATLAS:
            css = ob.AtlasStateSpace(rv, constraint)
            si = ob.ConstrainedSpaceInformation(css)
        else:
            css = ob.TangentBundleStateSpace(rv, constraint)
            si = ob.TangentBundleSpaceInformation(css)
        css.setDelta(float(delta))
        css.setLambda(float(lambda_))
        if space is not Space.PROJECTED:
            css.setRho(chart_radius(manifold.manifold_dim, rho))
            css.setEpsilon(float(epsilon))
            if exploration is not None:
                css.setExploration(float(exploration))
        super().__init__(og.SimpleSetup(si), si, callbacks)
        self.css = css
        self.keep(rv, constraint)
        self.on_close(constraint.release)
        self.ss.setStateValidityChecker(validity_function(self.to_array, is_valid, callbacks))
        self._ends: tuple[np.ndarray, np.ndarray] | None = None

    def to_array(self, state) -> np.ndarray:
        """A constrained state -> the ambient vector (N,)."""
        return np.array([state[i] for i in range(self.N)], dtype=float)

    def _state(self, x: np.ndarray):
        s = self.css.allocState()
        s.copy([float(v) for v in x])
        return s

    def solve_between(self, xa: np.ndarray, xb: np.ndarray, time_limit: float) -> bool:
        """True if an exact solution from xa to xb (on the manifold) was found in time."""
        start, goal = self._state(xa), self._state(xb)
        self.keep(start, goal)
        self.ss.setStartAndGoalStates(start, goal)
        if self.space is not Space.PROJECTED:
            self.css.anchorChart(start)
            self.css.anchorChart(goal)
        self.setup()
        self._ends = (np.asarray(xa, dtype=float), np.asarray(xb, dtype=float))
        return self.solve(time_limit)

    def waypoints(self, *, along_geodesics: bool = False) -> np.ndarray:
        """The solution's states (K, N); with `along_geodesics`, about delta apart.

        `PathGeometric.interpolate()` walks each edge the way the planner's motion checks
        did (charts for Atlas and TangentBundle, projections for Projected) and puts the
        states on the manifold, so a path densified from them follows what was checked.
        """
        path = og.PathGeometric(self.solution())
        if along_geodesics:
            path.interpolate()
        X = np.array([self.to_array(st) for st in path.getStates()], dtype=float)
        if self._ends is None:
            raise RuntimeError("waypoints() before solve_between()")
        X[0], X[-1] = self._ends
        return X

    def close(self) -> None:
        """Release as `OmplSetup.close`, and the constrained space."""
        super().close()
        self.css = None


__all__ = ["ConstrainedSetup", "OmplConstraint", "chart_radius"]
