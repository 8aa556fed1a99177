"""The configuration space of a planning group: the planning vector, its bounds and its checks.

The planning vector `q` (shape `(dof,)`) holds one value per group joint, in the model's
joint order: an angle [rad] for revolute and continuous joints, a distance [m] for
prismatic ones. A continuous joint is a circle: it is unbounded, sampled in [-pi, pi),
and differences between two values take the shorter way (the configuration space
as a product of lines and circles, Lozano-Perez 1983; LaValle, Planning Algorithms, 2006,
ch. 4). Pinocchio stores such a joint as (cos, sin): `q_pin` and `q_from_pin` map between
the two.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from planner.errors import InvalidValue, JointLimitViolation, JointNotFound, warn

JointKind = Literal["revolute", "continuous", "prismatic"]

LIMIT_TOLERANCE = 1e-4  # [rad] or [m]: start/goal values this close outside a limit are clamped


@dataclass(frozen=True)
class Joint:
    """A joint of the planning group."""

    name: str
    kind: JointKind
    lower: float  # [rad] or [m]; -inf for a continuous joint
    upper: float  # [rad] or [m]; +inf for a continuous joint
    index: int  # position in the planning vector


def _read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


@dataclass(frozen=True, slots=True, eq=False)
class ConfigurationSpace:
    """The planning vector of a robot's planning group: bounds, wrapping, checks, named states.

    Built by `Robot` from its reduced model; immutable (its arrays are read-only), so
    robots derived for attached bodies or padding share it. Every array is (dof,).
    """

    joints: tuple[Joint, ...]
    pin_slices: tuple[tuple[int, int], ...]  # (index, size) of each joint in Pinocchio's q
    nq: int  # size of Pinocchio's q
    locked: tuple[str, ...] = ()  # joints held at fixed values, outside the space
    other_joints: frozenset[str] = frozenset()  # the robot's joints outside the space
    group_states: Mapping[str, Mapping[str, float]] = field(default_factory=dict)  # SRDF states
    dof: int = field(init=False)
    names: tuple[str, ...] = field(init=False)  # joint names, in planning-vector order
    lower: np.ndarray = field(init=False)  # [rad] or [m]; -inf for continuous joints
    upper: np.ndarray = field(init=False)  # [rad] or [m]; +inf for continuous joints
    continuous: np.ndarray = field(init=False)  # bool: the joint is a circle
    sampling_lower: np.ndarray = field(init=False)  # `lower`, with -pi for continuous joints
    sampling_upper: np.ndarray = field(init=False)  # `upper`, with +pi for continuous joints
    same_as_pin: bool = field(init=False)  # no continuous joint: q is Pinocchio's q

    def __post_init__(self) -> None:
        if len(self.pin_slices) != len(self.joints):
            raise InvalidValue("configuration space", "needs one Pinocchio slice per joint")
        continuous = np.array([j.kind == "continuous" for j in self.joints], dtype=bool)
        lower = np.array([j.lower for j in self.joints], dtype=float)
        upper = np.array([j.upper for j in self.joints], dtype=float)
        derived = {
            "dof": len(self.joints),
            "names": tuple(j.name for j in self.joints),
            "lower": _read_only(lower),
            "upper": _read_only(upper),
            "continuous": _read_only(continuous),
            "sampling_lower": _read_only(np.where(continuous, -np.pi, lower)),
            "sampling_upper": _read_only(np.where(continuous, np.pi, upper)),
            "same_as_pin": not continuous.any(),
        }
        for name, value in derived.items():
            object.__setattr__(self, name, value)

    def __repr__(self) -> str:
        return f"ConfigurationSpace(dof={self.dof}, joints={list(self.names)})"

    # -- points of the space ----------------------------------------------------------

    def neutral(self) -> np.ndarray:
        """The middle of the joint ranges (0 for continuous joints), shape (dof,)."""
        return np.where(self.continuous, 0.0, 0.5 * (self.sampling_lower + self.sampling_upper))

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A configuration drawn uniformly within the limits, shape (dof,)."""
        return rng.uniform(self.sampling_lower, self.sampling_upper)

    def named_state(self, name: str) -> np.ndarray:
        """A configuration from the SRDF's group states (e.g. 'ready'), shape (dof,).

        Joints the state does not name keep their `neutral` values.
        """
        values = self.group_states.get(name)
        if values is None:
            known = ", ".join(sorted(self.group_states))
            raise InvalidValue(f"named state '{name}'", f"not in the SRDF; known: {known}")
        return self.configuration_from_names(
            list(values), list(values.values()), f"group state '{name}'", base=self.neutral()
        )

    # -- Pinocchio's configuration ----------------------------------------------------

    def q_pin(self, q: np.ndarray) -> np.ndarray:
        """Planning vector (dof,) to Pinocchio configuration (nq,); `q` itself if they agree."""
        if self.same_as_pin:
            return q
        out = np.empty(self.nq)
        for (iq, nq), v in zip(self.pin_slices, q, strict=True):
            if nq == 1:
                out[iq] = v
            else:
                out[iq] = np.cos(v)
                out[iq + 1] = np.sin(v)
        return out

    def q_from_pin(self, qp: np.ndarray) -> np.ndarray:
        """Pinocchio configuration (nq,) to planning vector (dof,), angles in [-pi, pi]."""
        if self.same_as_pin:
            return np.array(qp, dtype=float)
        out = np.empty(self.dof)
        for i, (iq, nq) in enumerate(self.pin_slices):
            out[i] = qp[iq] if nq == 1 else np.arctan2(qp[iq + 1], qp[iq])
        return out

    # -- arithmetic on circles --------------------------------------------------------

    def wrap(self, q: np.ndarray) -> np.ndarray:
        """Continuous joints wrapped into [-pi, pi); (..., dof)."""
        if self.same_as_pin:
            return q
        q = np.array(q, dtype=float)
        q[..., self.continuous] = (q[..., self.continuous] + np.pi) % (2 * np.pi) - np.pi
        return q

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """q1 - q0, the shorter way for continuous joints; (..., dof)."""
        d = np.asarray(q1, dtype=float) - np.asarray(q0, dtype=float)
        if not self.same_as_pin:
            d[..., self.continuous] = (d[..., self.continuous] + np.pi) % (2 * np.pi) - np.pi
        return d

    # -- user configurations ----------------------------------------------------------

    def as_configuration(self, values, what: str = "configuration") -> np.ndarray:
        """Normalise to a float array (dof,); raise on wrong length or NaN."""
        try:
            q = np.asarray(values, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise InvalidValue(what, f"not a vector of numbers: {values!r}") from None
        if q.shape != (self.dof,):
            raise InvalidValue(
                what, f"expected {self.dof} values ({', '.join(self.names)}), got {q.size}"
            )
        if not np.all(np.isfinite(q)):
            bad = [self.names[i] for i in np.flatnonzero(~np.isfinite(q))]
            raise InvalidValue(what, f"non-finite value for joint(s) {', '.join(bad)}")
        return q

    def configuration_from_names(
        self,
        names: Sequence[str],
        values: Sequence[float],
        what: str,
        *,
        base=None,
        ignore_unknown: bool = False,
    ) -> np.ndarray:
        """A planning vector from (name, value) pairs; joints not named keep `base`'s values.

        Names of locked or fixed joints are accepted and ignored (a MoveIt start state
        lists every joint). Unknown names raise `JointNotFound`, or with `ignore_unknown`
        (robot states captured on a fuller robot, e.g. MBM Fetch's wheels) are skipped
        with one warning.
        """
        if len(names) != len(values):
            raise InvalidValue(what, f"{len(names)} joint names but {len(values)} positions")
        q = self.neutral() if base is None else np.array(base, dtype=float)
        given = set()
        unknown = []
        index = {n: i for i, n in enumerate(self.names)}
        for n, v in zip(names, values, strict=True):
            if n in index:
                q[index[n]] = float(v)
                given.add(n)
            elif n in self.other_joints:
                continue
            elif ignore_unknown:
                unknown.append(n)
            else:
                raise JointNotFound(n, list(index) + list(self.locked))
        if unknown:
            warn(f"{what}: ignoring joint(s) this robot does not have: {', '.join(unknown)}")
        if base is None and len(given) != self.dof:
            missing = [n for n in self.names if n not in given]
            raise InvalidValue(what, f"no value for joint(s) {', '.join(missing)}")
        return self.as_configuration(q, what)

    def clamp_near_limits(
        self, q: np.ndarray, what: str, tolerance: float = LIMIT_TOLERANCE
    ) -> np.ndarray:
        """`q` with values at most `tolerance` outside a limit put onto it, with a warning.

        Real robot states sit outside a limit by float rounding (a URDF that says 3.14159,
        a state that says pi); MoveIt's start-state bounds fixing does the same. Values
        farther out are left for `check_configuration` to reject.
        """
        below = (q < self.lower) & (q >= self.lower - tolerance)
        above = (q > self.upper) & (q <= self.upper + tolerance)
        if not (below.any() or above.any()):
            return q
        fixed = np.where(below, self.lower, np.where(above, self.upper, q))
        moved = [
            f"{self.names[i]} {float(q[i])!r} -> {float(fixed[i])!r}"
            for i in np.flatnonzero(below | above)
        ]
        warn(f"{what}: clamped onto the joint limits (within {tolerance:g}): {', '.join(moved)}")
        return fixed

    def limit_violation(self, q: np.ndarray, tol: float = 1e-9) -> tuple[int, float] | None:
        """The first joint (index, value) outside its limits, or None."""
        bad = np.flatnonzero((q < self.lower - tol) | (q > self.upper + tol))
        return (int(bad[0]), float(q[bad[0]])) if bad.size else None

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        """True if every joint is inside its limits."""
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def check_configuration(self, values, what: str = "configuration") -> np.ndarray:
        """Normalise and check limits; raise `JointLimitViolation` naming the joint."""
        q = self.as_configuration(values, what)
        bad = self.limit_violation(q)
        if bad is not None:
            j = self.joints[bad[0]]
            raise JointLimitViolation(what, j.name, bad[1], j.lower, j.upper)
        return q
