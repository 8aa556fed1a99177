"""OMPL state spaces over a robot's planning vector, and numpy <-> OMPL state conversion.

Bounded joints share one `RealVectorStateSpace`; a continuous joint becomes an
`SO2StateSpace` (wrap-around distance and interpolation).
"""

from __future__ import annotations

import numpy as np
import ompl.base as ob
import ompl.geometric as og

from planner.model.robot import Robot


def real_vector_space(lower: np.ndarray, upper: np.ndarray) -> ob.RealVectorStateSpace:
    """A real-vector space with bounds `lower` <= x <= `upper` (n,)."""
    n = len(lower)
    space = ob.RealVectorStateSpace(n)
    b = ob.RealVectorBounds(n)
    for i in range(n):
        b.setLow(i, float(lower[i]))
        b.setHigh(i, float(upper[i]))
    space.setBounds(b)
    return space


class JointSpace:
    """An OMPL state space over a robot's planning vector, and the converters for it."""

    def __init__(self, robot: Robot):
        self.robot = robot
        self.dof = robot.dof
        cont = robot.space.continuous
        self.compound = bool(cont.any())
        if not self.compound:
            self.space = real_vector_space(robot.space.lower, robot.space.upper)
            self._layout: list[tuple[str, list[int]]] = [("rv", list(range(self.dof)))]
        else:
            self.space = ob.CompoundStateSpace()
            self._layout = []
            run: list[int] = []
            for i in range(self.dof):
                if cont[i]:
                    if run:
                        self._add_real(run)
                        run = []
                    self.space.addSubspace(ob.SO2StateSpace(), 1.0)
                    self._layout.append(("so2", [i]))
                else:
                    run.append(i)
            if run:
                self._add_real(run)
            # KPIECE-style planners need a projection; a compound space has none by default.
            # Project on the largest real-vector part (its own default projection).
            real = [(len(idx), k) for k, (kind, idx) in enumerate(self._layout) if kind == "rv"]
            if real:
                self._projection = ob.SubspaceProjectionEvaluator(self.space, max(real)[1])
                self.space.registerDefaultProjection(self._projection)
        self._subspaces = [(k, kind, idx) for k, (kind, idx) in enumerate(self._layout)]
        self._wrap = robot.space.wrap

    def _add_real(self, idx: list[int]) -> None:
        lower, upper = self.robot.space.lower[idx], self.robot.space.upper[idx]
        self.space.addSubspace(real_vector_space(lower, upper), 1.0)
        self._layout.append(("rv", list(idx)))

    def to_array(self, state) -> np.ndarray:
        """OMPL state -> planning vector (dof,)."""
        if not self.compound:
            return np.array(state[0 : self.dof], dtype=float)
        q = np.empty(self.dof)
        for k, kind, idx in self._subspaces:
            sub = state[k]
            if kind == "so2":
                q[idx[0]] = sub.value
            else:
                for j, i in enumerate(idx):
                    q[i] = sub[j]
        return q

    def set_state(self, state, q: np.ndarray) -> None:
        """Write planning vector `q` into OMPL `state` (continuous joints wrapped)."""
        if not self.compound:
            state[0 : self.dof] = [float(v) for v in q]
            return
        q = self._wrap(q)
        for k, kind, idx in self._subspaces:
            sub = state[k]
            if kind == "so2":
                sub.value = float(q[idx[0]])
            else:
                for j, i in enumerate(idx):
                    sub[j] = float(q[i])

    def new_state(self, q: np.ndarray):
        """A newly allocated OMPL state holding `q` (owned by Python)."""
        s = self.space.allocState()
        self.set_state(s, q)
        return s

    def path_to_array(self, path: og.PathGeometric) -> np.ndarray:
        """PathGeometric -> (N, dof) array."""
        n = path.getStateCount()
        if n == 0:
            return np.zeros((0, self.dof))
        return np.array([self.to_array(path.getState(k)) for k in range(n)])


__all__ = ["JointSpace", "real_vector_space"]
