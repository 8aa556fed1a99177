"""The constraint manifold, the projection onto it, and discrete geodesics: numpy only.

A constraint's error `e(q)` (k,) must lie in a region: equality rows in a point,
inequality rows (cones, slabs, TSR bounds) in a box or a ball. OMPL's constrained spaces
want `F(x) = 0`; inequalities enter F in one of two ways, and in both a state inside an
inequality's bounds is left where it is (nothing drags it to the boundary):

- **violations** (`slack=False`, x = q): each block contributes `e - closest(e)`, its
  distance vector to the region, zero anywhere inside. The Jacobian handed to OMPL is
  `J = de/dq` (full rank), so Atlas and TangentBundle charts follow the level sets of e.
- **slack variables** (`slack=True`): inequality row i gets a slack `s_i` in the row's
  region and the manifold is

      M = {x = [q; s] : F(x) = 0},   F = [e_eq(q) - c; e_in(q) - s],
      J_F = [[J_eq, 0], [J_in, -I]],

  full rank even where the inequality is inactive (the rows of `-I`); its dimension is
  that of the joint space minus the equality rows, so charts span the region's interior.

The projection is Newton's method on the constraint with damped least-squares steps
(Siciliano, Sciavicco, Villani and Oriolo, "Robotics: Modelling, Planning and Control",
Springer 2009, Sec. 3.7; Kingston, Moll and Kavraki, "Exploring implicit spaces for
constrained sampling-based planning", IJRR 2019, for its use in constrained spaces):
steps `dx = -J_F^T (J_F J_F^T + lambda^2 I)^-1 F`, damped
only near a singularity, joints and slacks kept in their bounds by an active set (a
coordinate that would leave its bound stops there and the others take the rest of the
correction). Once on the manifold, an optional null-space motion (the gradient
projection of Liegeois, "Automatic supervisory control of the configuration and behavior
of multibody mechanisms", IEEE Trans. SMC 1977) climbs an objective without leaving it:
`dx = beta (I - J_F^+ J_F) h` with `h = grad w(q)` (for clearance: the hull distance to
the nearest obstacle, through its witness point and point Jacobian, plus the joint-range
cost; `planner.kinematics.clearance`), then Newton again to remove the second-order drift.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.constraints.base import Constraint
from planner.constraints.regions import BallRegion, BoxRegion, Equality
from planner.errors import InvalidValue
from planner.kinematics.linalg import newton_correction, pseudo_inverse
from planner.kinematics.nullspace import Objective
from planner.model.robot import Robot


class Manifold:
    """`M = {x : F(x) = 0}` of one (possibly stacked) constraint; see the module docstring.

    `x` arrays are (n + m,): the planning vector q (n,) then the scaled slacks sigma (m,);
    m = 0 without slacks. An inequality row's slack is `s = c + alpha sigma`, `c` the
    centre of its interval and `alpha` its half-width (a ball: its radius), so every sigma
    lives in [-1, 1] (or the unit ball): a 2-degree cone is as wide, in the planner's
    coordinates, as a joint's travel of a radian. Unscaled, charts (Atlas, TangentBundle)
    would mostly step out of such a thin region; the scaling changes nothing else (the
    manifold is the same set of q).
    """

    def __init__(self, robot: Robot, constraint: Constraint, *, slack: bool = True):
        if constraint.robot is not robot:
            raise InvalidValue("constraint", "was built for another robot")
        self.robot = robot
        self.constraint = constraint
        self.slack = slack
        n, k = robot.dof, constraint.dim
        # without slacks: F is each block's violation (0 anywhere inside its region)
        self._violation = [(rows, region) for rows, region, _ in constraint.blocks]
        free = np.zeros(k, dtype=bool)
        target = np.zeros(k)
        centre: list[float] = []
        scale: list[float] = []
        self.balls: list[slice] = []  # sigma slices that must lie in the unit ball
        for rows, region, _ in constraint.blocks:
            idx = np.arange(k)[rows]
            if isinstance(region, Equality):
                continue
            if not slack:
                if not isinstance(region, BoxRegion | BallRegion):
                    raise InvalidValue(constraint.name, f"unsupported region {region!r}")
                continue
            if isinstance(region, BoxRegion):
                fr = region.free_rows
                target[idx[~fr]] = region.lower[~fr]
                free[idx[fr]] = True
                lo, hi = region.lower[fr], region.upper[fr]
                centre += (0.5 * (lo + hi)).tolist()
                scale += (0.5 * (hi - lo)).tolist()
            elif isinstance(region, BallRegion):
                free[idx] = True
                start = n + len(centre)
                centre += [0.0] * region.dim
                scale += [region.radius] * region.dim
                self.balls.append(slice(start, start + region.dim))
            else:
                raise InvalidValue(constraint.name, f"unsupported region {region!r}")
        self.n, self.k = n, k
        self.free = np.flatnonzero(free)
        self.eq = np.flatnonzero(~free)
        self.target = target[self.eq]
        self.centre = np.array(centre)
        self.scale = np.array(scale)
        self.m = len(self.free)
        self.ambient_dim = n + self.m
        self.manifold_dim = self.ambient_dim - k
        if self.manifold_dim < 1:
            raise InvalidValue(
                constraint.name, f"{len(self.eq)} equality rows leave no freedom to a {n}-joint arm"
            )
        self.lower = np.concatenate([robot.space.sampling_lower, -np.ones(self.m)])
        self.upper = np.concatenate([robot.space.sampling_upper, np.ones(self.m)])
        self._J = np.zeros((k, self.ambient_dim))
        self._J[self.free, n + np.arange(self.m)] = -self.scale
        self._F = np.zeros(k)
        self._plain = self.m == 0 and all(isinstance(r, Equality) for _, r in self._violation)
        self._offset = np.zeros(k)
        self._offset[self.eq] = self.target
        self._offset[self.free] = self.centre
        self._S = -self._J[:, n:].copy()  # (k, m): scale at (free row, its slack)

    def __repr__(self) -> str:
        return (
            f"Manifold(ambient={self.ambient_dim}, codim={self.k}, slacks={self.m}, "
            f"constraint={self.constraint!r})"
        )

    def function(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """F(x) (k,), written into `out` if given."""
        out = self._F if out is None else out
        e = self.constraint.compute_error(x[: self.n])
        if self._plain:
            out[:] = e
        elif (
            self.slack
        ):  # e - [target; centre] - [0; scale * sigma], rows in the constraint's order
            out[:] = e - self._offset - self._S.dot(x[self.n :])
        else:
            for rows, region in self._violation:
                er = e[rows]
                if isinstance(region, BallRegion):  # the region's closest(), without its overhead
                    r2 = float(er.dot(er))
                    rad = region.radius
                    out[rows] = 0.0 if r2 <= rad * rad else er * (1.0 - rad / math.sqrt(r2))
                else:
                    out[rows] = er - region.closest(er)
        return out

    def jacobian(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """dF/dx (k, n + m), written into `out` if given."""
        J = self.constraint.compute_jacobian(x[: self.n])
        if out is None:
            self._J[:, : self.n] = J
            return self._J
        if self._plain:
            out[:] = J
        else:
            out[:, : self.n] = J
            out[:, self.n :] = self._J[:, self.n :]
        return out

    def lift(self, q: np.ndarray) -> np.ndarray:
        """X = [q; sigma] with each slack at the point of its region closest to e(q)."""
        q = np.asarray(q, dtype=float)
        x = np.concatenate([q, np.zeros(self.m)])
        if self.m:
            e = self.constraint.compute_error(q)
            x[self.n :] = (e[self.free] - self.centre) / self.scale
            self.clamp(x)
        return x

    def clamp(self, x: np.ndarray) -> None:
        """Put joints and slacks back into their bounds and balls (in place)."""
        np.clip(x, self.lower, self.upper, out=x)
        for sl in self.balls:
            norm = np.linalg.norm(x[sl])
            if norm > 1.0:
                x[sl] /= norm

    def in_regions(self, x: np.ndarray, slack: float = 1e-9) -> bool:
        """True if q is in its limits and every slack in its box and ball."""
        if np.any(x < self.lower - slack) or np.any(x > self.upper + slack):
            return False
        return all(np.linalg.norm(x[sl]) <= 1.0 + slack for sl in self.balls)


@dataclass(frozen=True)
class ProjectionSettings:
    """Knobs of the damped Newton projection."""

    tolerance: float = 1e-4  # on |F| ([m] and [rad] rows together)
    max_iterations: int = 30
    max_step: float = 0.5  # [rad] largest joint change in one Newton step
    damping: float = 0.05  # DLS lambda_max, applied near singularities
    singular_threshold: float = 0.05  # DLS eps: damping starts when sigma_min < eps


class Projector:
    """Damped Newton projection onto a `Manifold`, joints and slacks kept in bounds."""

    def __init__(self, manifold: Manifold, settings: ProjectionSettings | None = None):
        self.manifold = manifold
        self.settings = settings or ProjectionSettings()
        s = self.settings
        self._eps2, self._lam2 = s.singular_threshold**2, s.damping**2
        self.calls = 0

    def newton(self, x: np.ndarray, max_iterations: int | None = None) -> bool:
        """Project x onto the manifold in place; True if |F| <= tolerance."""
        M = self.manifold
        s = self.settings
        self.calls += 1
        return newton_correction(
            x,
            M.function,
            M.jacobian,
            tolerance=s.tolerance,
            max_iterations=s.max_iterations if max_iterations is None else max_iterations,
            eps2=self._eps2,
            lam2=self._lam2,
            max_step=s.max_step,
            lower=M.lower,
            upper=M.upper,
            clamp=M.clamp,
        )

    def geodesic(
        self,
        xa: np.ndarray,
        xb: np.ndarray,
        step: float,
        *,
        accept=None,
        max_states: int = 10_000,
        max_length: float = np.inf,
    ) -> np.ndarray | None:
        """States (N, n + m) from xa to xb on the manifold, at most `step` apart, or None.

        OMPL's discrete geodesic for a projected space: step `step` towards xb, project,
        repeat; give up when a projection fails, jumps (more than 2 steps) or makes no
        progress. xa and xb must be on the manifold. `accept(x_prev, x_next)`, if given,
        is asked about every new piece as it is made, and a False ends the walk (None).
        The walk also ends (None) once its joint-space length so far plus the joint-space
        distance left exceeds `max_length` (it can no longer be shorter than that).
        """
        n = self.manifold.n
        pts = [np.array(xa, dtype=float)]
        x = pts[0].copy()
        xb = np.array(xb, dtype=float)
        d = float(np.linalg.norm(xb - x))
        walked = 0.0
        while d > step:
            y = x + (step / d) * (xb - x)
            if not self.newton(y) or np.linalg.norm(y - x) > 2 * step:
                return None
            nd = float(np.linalg.norm(xb - y))
            if nd >= d or len(pts) >= max_states:
                return None
            walked += float(np.linalg.norm((y - x)[:n]))
            if walked + float(np.linalg.norm((xb - y)[:n])) > max_length:
                return None
            if accept is not None and not accept(x, y):
                return None
            pts.append(y)
            x, d = y, nd
        if accept is not None and not accept(x, xb):
            return None
        pts.append(xb)
        return np.array(pts)


@dataclass(frozen=True)
class NullSpaceStepSettings:
    """Knobs of the null-space motion that follows a projection."""

    steps: int = 4  # at most this many accepted or rejected steps
    max_step: float = 0.08  # [rad] largest joint change of one null-space step
    min_step: float = 0.01  # [rad] stop when the step has shrunk below this
    corrections: int = 6  # Newton iterations back onto the manifold after each step
    check_improvement: bool = True  # keep a step only if w grew (one more objective evaluation)


class NullSpaceStep:
    """Climb an objective w(q) by motion in the null space of `J_F`, staying on the manifold.

    `dx = beta N [grad w; 0]`, `N = I - J_F^+ J_F`, scaled so that no joint moves more than
    the current step, then Newton back onto the manifold (the null-space motion leaves it
    only at second order). A step is kept if w increases and the projection succeeds;
    otherwise the step is halved (as `null_space_ascent` does for a pose).
    Inequality rows that are inactive do not restrict the motion: their slacks follow.
    """

    def __init__(
        self,
        projector: Projector,
        objective: Objective,
        settings: NullSpaceStepSettings | None = None,
    ):
        self.projector = projector
        self.objective = objective
        self.settings = settings or NullSpaceStepSettings()
        self.accepted = 0

    def __call__(self, x: np.ndarray) -> bool:
        """Move x (on the manifold, in place) up the objective; True if it moved."""
        M = self.projector.manifold
        s = self.settings
        n = M.n
        check = s.check_improvement
        w = self.objective.value(x[:n]) if check else 0.0
        step = s.max_step
        moved = False
        h = np.zeros(M.ambient_dim)
        for _ in range(s.steps):
            h[:n] = self.objective.gradient(x[:n])
            J = M.jacobian(x)
            d = h - pseudo_inverse(J) @ (J @ h)
            peak = np.abs(d[:n]).max()
            if peak < 1e-12:
                break
            while step >= s.min_step:
                y = x + (step / peak) * d
                M.clamp(y)
                if self.projector.newton(y, s.corrections):
                    wy = self.objective.value(y[:n]) if check else 1.0
                    if wy > w:
                        x[:] = y
                        w = wy
                        moved = True
                        self.accepted += 1
                        step = min(s.max_step, 2 * step)
                        break
                step /= 2
            else:
                break
        return moved


__all__ = [
    "Manifold",
    "NullSpaceStep",
    "NullSpaceStepSettings",
    "ProjectionSettings",
    "Projector",
]
