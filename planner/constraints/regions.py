"""Where a constraint's error must lie: a point (equality), a box or a ball (inequalities).

A constraint maps a configuration to an error vector `e(q)` (k,); its region says which
errors are acceptable. Equality rows must be zero; a box bounds each row; a ball bounds
the norm of the whole vector (a cone of directions, a sphere of positions). The residual
of a configuration is the distance from `e(q)` to the region: zero inside, however far
inside, so an inequality never drags a state that satisfies it towards its boundary.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.errors import InvalidValue


class Region:
    """An acceptable set of error vectors (k,)."""

    dim: int

    def distance(self, e: np.ndarray) -> float:
        """Euclidean distance from `e` to the region (0 inside)."""
        return float(np.linalg.norm(e - self.closest(e)))

    def closest(self, e: np.ndarray) -> np.ndarray:
        """The point of the region closest to `e`."""
        raise NotImplementedError

    def distances(self, E: np.ndarray) -> np.ndarray:
        """Distance (N,) of every row of E (N, k) to the region."""
        return np.linalg.norm(E - np.array([self.closest(e) for e in E]), axis=1)

    @property
    def free_rows(self) -> np.ndarray:
        """Boolean mask (k,) of the rows that may vary (they get a slack variable)."""
        raise NotImplementedError


@dataclass(frozen=True)
class Equality(Region):
    """`e = 0`."""

    dim: int

    def closest(self, e: np.ndarray) -> np.ndarray:
        """The origin."""
        return np.zeros_like(e)

    def distances(self, E: np.ndarray) -> np.ndarray:
        """|e| of every row."""
        return np.linalg.norm(E, axis=1)

    @property
    def free_rows(self) -> np.ndarray:
        """No row may vary."""
        return np.zeros(self.dim, dtype=bool)

    def __repr__(self) -> str:
        return f"Equality({self.dim})"


@dataclass(frozen=True)
class BoxRegion(Region):
    """`lower <= e <= upper` row by row; rows with `lower == upper` are equalities."""

    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self):
        lo = np.atleast_1d(np.asarray(self.lower, dtype=float))
        hi = np.atleast_1d(np.asarray(self.upper, dtype=float))
        if lo.shape != hi.shape or lo.ndim != 1:
            raise InvalidValue("box region", f"bounds of shapes {lo.shape} and {hi.shape}")
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise InvalidValue("box region", "bounds must be finite")
        if np.any(lo > hi):
            raise InvalidValue("box region", f"lower {lo.tolist()} above upper {hi.tolist()}")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)

    @property
    def dim(self) -> int:  # type: ignore[override]
        """Number of rows."""
        return len(self.lower)

    def closest(self, e: np.ndarray) -> np.ndarray:
        """`e` clipped to the box."""
        return np.clip(e, self.lower, self.upper)

    def distances(self, E: np.ndarray) -> np.ndarray:
        """|e - clip(e)| of every row."""
        return np.linalg.norm(E - np.clip(E, self.lower, self.upper), axis=1)

    @property
    def free_rows(self) -> np.ndarray:
        """Rows with a proper interval."""
        return self.upper > self.lower

    def __repr__(self) -> str:
        return f"BoxRegion({self.lower.tolist()}, {self.upper.tolist()})"


@dataclass(frozen=True)
class BallRegion(Region):
    """`|e| <= radius`."""

    dim: int
    radius: float

    def __post_init__(self):
        if not (np.isfinite(self.radius) and self.radius > 0):
            raise InvalidValue("ball region", f"radius must be positive, got {self.radius}")

    def closest(self, e: np.ndarray) -> np.ndarray:
        """`e` scaled back onto the ball if outside."""
        n = float(np.linalg.norm(e))
        return e if n <= self.radius else e * (self.radius / n)

    def distances(self, E: np.ndarray) -> np.ndarray:
        """max(0, |e| - radius) of every row."""
        return np.maximum(np.linalg.norm(E, axis=1) - self.radius, 0.0)

    @property
    def free_rows(self) -> np.ndarray:
        """Every row."""
        return np.ones(self.dim, dtype=bool)

    def __repr__(self) -> str:
        return f"BallRegion({self.dim}, radius={self.radius:g})"


__all__ = ["BallRegion", "BoxRegion", "Equality", "Region"]
