"""Several constraints at once: errors and Jacobians stacked into one task vector."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from planner.constraints.base import Constraint
from planner.constraints.regions import Region
from planner.errors import InvalidValue
from planner.kinematics.kinematics import Kinematics


class StackedConstraint(Constraint):
    """Members' errors one above the other, `e = [e_1; e_2; ...]`, `J = [J_1; J_2; ...]`.

    Every member keeps its own region and tolerance (`blocks`); all share one
    `Kinematics`, so the stack costs one forward-kinematics pass per call. Nested stacks
    are flattened.
    """

    members: list[Constraint]

    def __init__(self, constraints: Sequence[Constraint], *, name: str = ""):
        members: list[Constraint] = []
        for c in constraints:
            if not isinstance(c, Constraint):
                raise InvalidValue("stacked constraint", f"not a constraint: {c!r}")
            members += c.members if isinstance(c, StackedConstraint) else [c]
        if not members:
            raise InvalidValue("stacked constraint", "needs at least one constraint")
        robot = members[0].robot
        super().__init__(robot, tolerance=min(c.tolerance for c in members), name=name or "stack")
        for c in members:
            c.use_kinematics(self.kinematics)
        self.members = members
        offsets = np.cumsum([0] + [c.dim for c in members])
        self._slices = [
            slice(int(a), int(b)) for a, b in zip(offsets[:-1], offsets[1:], strict=True)
        ]
        self.dim = int(offsets[-1])

    def __repr__(self) -> str:
        return f"StackedConstraint({self.members!r})"

    @property
    def region(self) -> Region:  # type: ignore[override]
        """A stack has one region per member: see `blocks`."""
        raise InvalidValue(self.name, "a stacked constraint has one region per member (blocks)")

    @property
    def blocks(self) -> list[tuple[slice, Region, Constraint]]:
        """(rows, region, member) of every member."""
        return [(s, c.region, c) for s, c in zip(self._slices, self.members, strict=True)]

    def use_kinematics(self, kin: Kinematics) -> None:
        """Share `kin` with every member."""
        super().use_kinematics(kin)
        for c in self.members:
            c.use_kinematics(kin)

    def error(self, kin: Kinematics) -> np.ndarray:
        """[e_1; e_2; ...] (k,)."""
        return np.concatenate([c.error(kin) for c in self.members])

    def jacobian(self, kin: Kinematics) -> np.ndarray:
        """[J_1; J_2; ...] (k, nv)."""
        return np.vstack([c.jacobian(kin) for c in self.members])
