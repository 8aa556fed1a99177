"""IK solution families: the pieces of a pose's self-motion manifold that joint limits leave apart.

For a target pose, a redundant arm's solutions form a manifold (a curve for 7 joints and
a full pose). For a non-redundant arm the solutions are finitely many postures, told
apart by the signs of their joint angles (Siciliano et al., "Robotics: Modelling,
Planning and Control", 2009, Sec. 2.12; Burdick, "On the inverse kinematics of redundant
manipulators: characterization of the self-motion manifolds", ICRA 1989, for the
redundant case); for a redundant arm the definition used here is:

    Two solutions are in the same family if a self-motion (a path along which the
    target pose is held) joins them without leaving the joint limits and without
    passing through a singularity (sigma_min(J) below a threshold).

For shoulder-elbow-wrist arms like the Panda this is the classical picture: the discrete
branches are told apart by the signs of the shoulder, elbow and wrist joints (q2, q4,
q6 for the Panda; Shimizu et al. 2008's global configuration of S-R-S arms: crossing
q2 = 0 aligns axes 1 and 3), and along a branch the redundancy parameter (the arm angle,
or q7 for the Panda as in He and Liu 2021) sweeps an interval that joint limits cut
into pieces, one family each. Each family reports those signs (`signature`) and the
interval of the last joint over its traced arc (`redundancy_range`).

How families are found: IK from random seeds gives solutions; with one degree of
redundancy the self-motion through a solution is a curve, traced both ways from it
(tangent: the Jacobian's null vector; each point corrected back onto the pose) until it
closes, meets a limit or a singularity. A solution on a traced arc joins that family,
any other starts a new one. With more redundancy, a solution joins a family when a
null-space walk from the nearest member reaches it (sound, not complete: a family may
be split in two if the walk is blocked). Each family's representative is the point of
its arc (or members) farthest from the joint limits (and, given a world, from the
obstacles), optionally pushed further along the self-motion by null-space ascent of
Liegeois' joint-range cost plus the obstacle clearance, kept only if it improves.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from planner.collision.distance import ClearanceQuery
from planner.errors import InvalidValue
from planner.kinematics.ik import IkSettings, IkSolver, as_target
from planner.kinematics.linalg import newton_correction
from planner.kinematics.nullspace import (
    ClearanceObjective,
    JointLimitObjective,
    NullSpaceSettings,
    Objective,
    WeightedSum,
    limit_margin,
    null_space_ascent,
)
from planner.model.robot import Robot


@dataclass(frozen=True)
class FamilySettings:
    """Knobs of the family sampler."""

    samples: int = 24  # IK solutions sought, each from a random seed
    # one attempt per seed, no time-budgeted restarts: the same seed gives the same families
    ik: IkSettings = field(default_factory=lambda: IkSettings(restarts=False, time_budget=0.05))
    trace_step: float = 0.04  # [rad] spacing of the traced self-motion points
    join_distance: float = 0.03  # [rad] a solution this close to a traced point is on that arc
    min_singular_value: float = 1e-3  # the self-motion stops where sigma_min(J) drops below this
    max_trace_points: int = 2000  # per direction
    walk_steps: int = 300  # null-space walk budget (redundancy > 1)
    push: bool = True  # push representatives toward clearance in the null space
    clearance_weight: float = 1.0  # weight of obstacle clearance [1/m] against the limit cost
    seed: int = 0

    def __post_init__(self):
        if self.samples < 1:
            raise InvalidValue("family setting 'samples'", "expected at least 1")
        for name in ("trace_step", "join_distance", "min_singular_value"):
            if not getattr(self, name) > 0:
                raise InvalidValue(f"family setting '{name}'", "expected a positive number")


@dataclass(frozen=True)
class IkFamily:
    """One family: a representative solution, the solutions found in it and its traced arc."""

    id: int
    representative: np.ndarray  # (dof,) within limits, on the target within tolerance
    members: np.ndarray  # (k, dof) IK solutions that fell into this family
    arc: np.ndarray  # (m, dof) traced self-motion points (redundancy 1), else the members
    closed: bool  # the self-motion loop closes inside the limits
    ends: tuple[str, ...]  # why the trace stopped each way: limit | singular | lost | length
    signature: tuple[int, ...]  # signs of the branch joints at the representative
    redundancy_range: tuple[float, float]  # the last joint's interval over the arc [rad]


@dataclass(frozen=True)
class FamilyResult:
    """Every family found for one target."""

    families: tuple[IkFamily, ...]
    solutions: int  # IK solutions found (out of `samples`)
    time: float  # [s]

    @property
    def solved(self) -> bool:
        """True if at least one solution was found."""
        return bool(self.families)

    def representatives(self) -> np.ndarray:
        """(families, dof) one configuration per family."""
        return np.array([f.representative for f in self.families])


def branch_joints(robot: Robot) -> tuple[int, ...]:
    """Joints whose signs separate a shoulder-elbow-wrist arm's branches (q2, q4, q6 of 7)."""
    return (1, 3, 5) if robot.dof == 7 else ()


class FamilySampler:
    """Samples IK solutions of a target and sorts them into families (see the module docstring)."""

    def __init__(
        self,
        robot: Robot,
        frame: str | int | None = None,
        settings: FamilySettings | None = None,
        *,
        world=None,
    ):
        self.robot = robot
        self.settings = settings or FamilySettings()
        self.solver = IkSolver(robot, frame, replace(self.settings.ik, seed=self.settings.seed))
        self.frame_id = self.solver.frame_id
        self.rows = slice(0, 3) if self.solver.settings.position_only else slice(0, 6)
        self.redundancy = robot.dof - (3 if self.solver.settings.position_only else 6)
        self.rng = np.random.default_rng(self.settings.seed)
        self.objective: Objective = JointLimitObjective(robot)
        self._clearance: ClearanceObjective | None = None
        if world is not None and world.obstacles:
            self._clearance = ClearanceObjective(robot, ClearanceQuery(robot, world))
            self.objective = WeightedSum(
                [(1.0, self.objective), (self.settings.clearance_weight, self._clearance)]
            )

    def __repr__(self) -> str:
        return f"FamilySampler({self.robot.name!r}, frame={self.solver.frame!r})"

    def score(self, q: np.ndarray) -> float:
        """How good a representative is: limit margin plus weighted obstacle clearance.

        The margin is a fraction of the joint range; the clearance [m] is capped at the
        clearance objective's influence distance.
        """
        value = limit_margin(self.robot, q)
        if self._clearance is not None:
            value += self.settings.clearance_weight * self._clearance.value(q)
        return value

    # -- self-motion ---------------------------------------------------------------------

    def _correct(self, q: np.ndarray, T) -> np.ndarray | None:
        """Newton steps back onto the target (the solver's); None if they do not converge."""
        x = np.array(q, dtype=float)
        ok = newton_correction(
            x,
            lambda y: -self.solver.error(y, T),
            self.solver.jacobian,
            tolerance=self.solver.settings.tolerance,
            max_iterations=8,
            stall=None,
        )
        return x if ok else None

    def _within(self, q: np.ndarray) -> bool:
        return self.robot.space.within_limits(q, tol=0.0)

    def trace(self, q0: np.ndarray, target) -> tuple[np.ndarray, bool, tuple[str, ...]]:
        """The self-motion arc (m, dof) through q0, whether it closes, and why each way stopped.

        Only for one degree of redundancy: the tangent is the Jacobian's null vector.
        """
        if self.redundancy != 1:
            raise InvalidValue(
                "self-motion trace", f"needs one degree of redundancy, not {self.redundancy}"
            )
        T = as_target(target, position_only=self.solver.settings.position_only)
        s = self.settings
        h = s.trace_step
        branches: list[list[np.ndarray]] = []
        ends: list[str] = []
        closed = False
        for direction in (1.0, -1.0):
            q = np.array(q0, dtype=float)
            branch: list[np.ndarray] = []
            t_prev = None
            end = "length"
            for k in range(s.max_trace_points):
                J = self.solver.jacobian(q)
                _, S, Vt = np.linalg.svd(J)
                if S[-1] < s.min_singular_value:
                    end = "singular"
                    break
                t = Vt[-1]
                if t_prev is None:
                    t = t * (direction * np.sign(t[np.argmax(np.abs(t))]))
                elif t @ t_prev < 0:
                    t = -t
                q_new = self._correct(q + h * t, T)
                if q_new is None:
                    end = "lost"
                    break
                if not self._within(q_new):
                    end = "limit"
                    break
                if k > 3 and np.linalg.norm(self.robot.space.difference(q_new, q0)) < h:
                    closed, end = True, "closed"
                    break
                branch.append(q_new)
                t_prev, q = t, q_new
            branches.append(branch)
            ends.append(end)
            if closed:
                break
        back = branches[1][::-1] if len(branches) > 1 else []
        arc = np.array(back + [np.array(q0, dtype=float)] + branches[0])
        return arc, closed, tuple(ends)

    def walk(self, q_from: np.ndarray, q_to: np.ndarray, target) -> bool:
        """True if a null-space walk, holding the pose within limits, leads from q_from to q_to."""
        T = as_target(target, position_only=self.solver.settings.position_only)
        s = self.settings
        q = np.array(q_from, dtype=float)
        for _ in range(s.walk_steps):
            d = self.robot.space.difference(q, q_to)
            dist = np.linalg.norm(d)
            if dist < s.join_distance:
                return True
            J = self.solver.jacobian(q)
            _, S, Vt = np.linalg.svd(J)
            if S[-1] < s.min_singular_value:
                return False
            V2 = Vt[J.shape[0] :]  # (redundancy, dof) basis of the null space
            t = V2.T @ (V2 @ d)
            norm = np.linalg.norm(t)
            if norm < 0.05 * dist:  # the target direction leaves the self-motion manifold
                return False
            q_new = self._correct(q + min(s.trace_step, norm) * t / norm, T)
            if q_new is None:
                return False
            if np.linalg.norm(self.robot.space.difference(q_new, q_to)) < s.join_distance:
                return True  # arrived (q_to itself is within limits, maybe on one)
            if not self._within(q_new):
                return False
            q = q_new
        return False

    # -- families ------------------------------------------------------------------------

    def _nearest(self, points: np.ndarray, q: np.ndarray) -> tuple[int, float]:
        d = np.linalg.norm(self.robot.space.difference(points, q[None, :]), axis=1)
        k = int(np.argmin(d))
        return k, float(d[k])

    def sample(self, target, *, q_seed: np.ndarray | None = None) -> FamilyResult:
        """Solutions from `samples` seeds (the first `q_seed`, else mid-range), in families."""
        t0 = time.perf_counter()
        s = self.settings
        T = as_target(target, position_only=self.solver.settings.position_only)
        index = FamilyIndex(self, T)
        space = self.robot.space
        found = 0
        for i in range(s.samples):
            seed = (q_seed if q_seed is not None else space.neutral()) if i == 0 else None
            if seed is None:
                seed = space.random_configuration(self.rng)
            res = self.solver.solve(T, seed, rng=self.rng)
            if not res.solved or not self._within(res.q):
                continue
            found += 1
            index.assign(res.q)
        families = tuple(self._family(i, f, T) for i, f in enumerate(index.arcs))
        return FamilyResult(families, found, time.perf_counter() - t0)

    def _family(self, index: int, f: _Arc, T) -> IkFamily:
        arc = f.arc
        rep = arc[int(np.argmax([self.score(q) for q in arc]))].copy()
        if self.settings.push:
            pushed = null_space_ascent(self.solver, T, rep, self.objective, NullSpaceSettings()).q
            e = self.solver.error(pushed, T)
            ok = e @ e < self.solver.settings.tolerance**2 and self._within(pushed)
            if ok and self.score(pushed) >= self.score(rep) and self.walk(rep, pushed, T):
                rep = pushed  # better, and still in the same family
        branch = branch_joints(self.robot)
        return IkFamily(
            id=index,
            representative=rep,
            members=np.array(f.members),
            arc=arc,
            closed=f.closed,
            ends=f.ends,
            signature=tuple(int(np.sign(rep[j])) for j in branch),
            redundancy_range=(
                float(min(arc[:, -1].min(), rep[-1])),
                float(max(arc[:, -1].max(), rep[-1])),
            ),
        )


@dataclass
class _Arc:
    """One family as traced so far: its self-motion arc and the solutions assigned to it."""

    arc: np.ndarray  # (m, dof)
    members: list[np.ndarray]
    closed: bool = False
    ends: tuple[str, ...] = ()
    traced: bool = True  # False: the arc is only its first member, traced when needed


class FamilyIndex:
    """The families of one fixed target pose, grown solution by solution.

    A solution belongs to a known family if a null-space walk from the nearest point of
    that family's arc reaches it (for one degree of redundancy only arcs passing near
    it are tried); otherwise it starts a new family, whose arc is traced (or, with more
    redundancy, is the solution itself, grown by each later member).

    `lazy`: a new family's arc is traced only when a later solution needs comparing
    with it (`traced()` traces the rest). The labels are the same, and a target whose
    first solution is the only one never pays for the trace (a few ms to tens of ms).
    """

    def __init__(self, sampler: FamilySampler, target, *, lazy: bool = False):
        self.sampler = sampler
        self.target = target
        self.lazy = lazy
        self.arcs: list[_Arc] = []

    def traced(self) -> list[_Arc]:
        """The arcs, every one traced."""
        for f in self.arcs:
            if not f.traced:
                arc, closed, ends = self.sampler.trace(f.members[0], self.target)
                f.arc, f.closed, f.ends, f.traced = arc, bool(closed), tuple(ends), True
        return self.arcs

    def assign(self, q: np.ndarray) -> int:
        """The family index of solution `q` (a new one if no known family reaches it)."""
        fs = self.sampler
        if self.lazy:
            self.traced()
        for i, f in enumerate(self.arcs):
            k, dist = fs._nearest(f.arc, q)
            if fs.redundancy == 1 and dist > 3 * fs.settings.join_distance:
                continue  # not on this traced arc
            if fs.walk(f.arc[k], q, self.target):
                f.members.append(q)
                if fs.redundancy != 1:
                    f.arc = np.vstack([f.arc, q])
                return i
        if fs.redundancy == 1 and self.lazy:
            self.arcs.append(_Arc(q[None, :].copy(), [q], traced=False))
        elif fs.redundancy == 1:
            arc, closed, ends = fs.trace(q, self.target)
            self.arcs.append(_Arc(arc, [q], bool(closed), tuple(ends)))
        else:
            self.arcs.append(_Arc(q[None, :].copy(), [q]))
        return len(self.arcs) - 1


def ik_families(
    robot: Robot,
    target,
    frame: str | int | None = None,
    settings: FamilySettings | None = None,
    *,
    world=None,
) -> FamilyResult:
    """Every IK family found for `target` (see `FamilySampler`)."""
    return FamilySampler(robot, frame, settings, world=world).sample(target)


__all__ = [
    "FamilyIndex",
    "FamilyResult",
    "FamilySampler",
    "FamilySettings",
    "IkFamily",
    "branch_joints",
    "ik_families",
]
