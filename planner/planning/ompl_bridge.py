"""The only module that builds OMPL states and spaces: numpy <-> OMPL conversion, written once.

Bounded joints share one `RealVectorStateSpace`; a continuous joint becomes an
`SO2StateSpace` (wrap-around distance and interpolation). Callbacks handed to OMPL
never raise (an exception in a callback can abort the process with some planners,
see STACK-NOTES): they record the exception, stop the planner, and `raise_pending()`
re-raises it after `solve()` returns.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.util as ou

from planner.model.robot import Robot
from planner.planning.motion import SegmentValidator

ou.setLogLevel(ou.LOG_WARN)
_BASE_SEED = 20261212
_seeded = False


def seed_ompl(seed: int) -> None:
    """Make OMPL's random streams a function of `seed` alone, whatever ran before.

    OMPL seeds each RNG it creates from one generator that can be seeded only before
    its first use; re-seeding later resets it to that first seed. So: reset to a fixed
    base, then advance by `seed` draws. Costs about 4 us per unit of seed.
    """
    global _seeded
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)  # the reset logs a (harmless) error message
    try:
        ou.RNG.setSeed(_BASE_SEED)
        _seeded = True
        for _ in range(int(seed)):
            ou.RNG()
    finally:
        ou.setLogLevel(level)


class Callbacks:
    """Holds the first exception raised inside an OMPL callback and stops the planner."""

    def __init__(self):
        self.error: BaseException | None = None
        self.ptc: ob.PlannerTerminationCondition | None = None
        self.tick: Callable[[], None] | None = None  # background work between checks

    def fail(self, e: BaseException) -> None:
        """Record `e` (the first one wins) and ask the planner to stop."""
        if self.error is None:
            self.error = e
        if self.ptc is not None:
            self.ptc.terminate()

    def raise_pending(self) -> None:
        """Re-raise the recorded exception, if any."""
        if self.error is not None:
            e, self.error = self.error, None
            raise e


class JointSpace:
    """An OMPL state space over a robot's planning vector, and the converters for it."""

    def __init__(self, robot: Robot):
        self.robot = robot
        self.dof = robot.dof
        cont = robot.continuous
        self.compound = bool(cont.any())
        if not self.compound:
            self.space = _real_vector(robot.lower, robot.upper)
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

    def _add_real(self, idx: list[int]) -> None:
        self.space.addSubspace(_real_vector(self.robot.lower[idx], self.robot.upper[idx]), 1.0)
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
        q = self.robot.wrap(q)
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

    def array_to_path(self, si: ob.SpaceInformation, qs: np.ndarray) -> og.PathGeometric:
        """(N, dof) array -> PathGeometric on `si`."""
        path = og.PathGeometric(si)
        s = self.space.allocState()
        for q in qs:
            self.set_state(s, q)
            path.append(s)
        return path


def _real_vector(lower: np.ndarray, upper: np.ndarray) -> ob.RealVectorStateSpace:
    n = len(lower)
    space = ob.RealVectorStateSpace(n)
    b = ob.RealVectorBounds(n)
    for i in range(n):
        b.setLow(i, float(lower[i]))
        b.setHigh(i, float(upper[i]))
    space.setBounds(b)
    return space


def validity_function(
    js: JointSpace, is_valid: Callable[[np.ndarray], bool], callbacks: Callbacks
) -> Callable:
    """A state validity function for OMPL that never raises."""
    to_array = js.to_array

    def valid(state) -> bool:
        try:
            if callbacks.tick is not None:
                callbacks.tick()
            return bool(is_valid(to_array(state)))
        except BaseException as e:  # noqa: BLE001 - must not propagate into OMPL
            callbacks.fail(e)
            return False

    return valid


class MotionValidator(ob.MotionValidator):
    """OMPL motion validator backed by a `SegmentValidator` (bisection order, geometric step)."""

    def __init__(
        self,
        si: ob.SpaceInformation,
        js: JointSpace,
        segments: SegmentValidator,
        callbacks: Callbacks,
    ):
        super().__init__(si)
        self._to_array = js.to_array
        self.segments = segments
        self._callbacks = callbacks
        self.valid_count = 0
        self.invalid_count = 0

    def checkMotion(self, s1, s2, *args) -> bool:  # noqa: N802 - OMPL's name
        """True if the straight motion s1 -> s2 is valid (s1 assumed valid)."""
        try:
            if self._callbacks.tick is not None:
                self._callbacks.tick()
            ok = self.segments.check(self._to_array(s1), self._to_array(s2))
        except BaseException as e:  # noqa: BLE001 - must not propagate into OMPL
            self._callbacks.fail(e)
            ok = False
        if ok:
            self.valid_count += 1
        else:
            self.invalid_count += 1
        return ok


class SampledGoalRegion(ob.GoalSampleableRegion):
    """A goal region fed by a goal sampler (`planner.planning.goal_sampling.GoalSampler`).

    OMPL draws the sampled goal configurations one by one (`sampleGoal`, up to
    `maxSampleCount`); `tick()`, called at every motion and state check, runs one more
    IK attempt every `period` calls until the sampler has enough families, so goals keep
    arriving while the planner runs (counted, not timed: a seed gives the same run). A
    state is in the region when its frame pose is within the goal's tolerance.
    """

    def __init__(self, si, js: JointSpace, sampler, callbacks: Callbacks, *, period: int = 40):
        super().__init__(si)
        self.setThreshold(1e-12)
        self._js = js
        self.sampler = sampler
        self._callbacks = callbacks
        self._given: set[int] = set()
        self._period = max(1, int(period))
        self._count = 0
        self.done = sampler.enough()

    def maxSampleCount(self) -> int:  # noqa: N802 - OMPL's name
        """Goals available so far."""
        return len(self.sampler.goals)

    def couldSample(self) -> bool:  # noqa: N802 - OMPL's name
        """True while goals exist or more may come."""
        return bool(self.sampler.goals) or not self.done

    def sampleGoal(self, state) -> None:  # noqa: N802 - OMPL's name
        """The goal not yet handed out that is nearest the start (the last again if none)."""
        try:
            k = self.sampler.next_goal(self._given)
            if k is None:
                k = len(self.sampler.goals) - 1
            self._given.add(k)
            self._js.set_state(state, self.sampler.goals[k].q)
        except BaseException as e:  # noqa: BLE001 - must not propagate into OMPL
            self._callbacks.fail(e)

    def distanceGoal(self, state) -> float:  # noqa: N802 - OMPL's name
        """How far the state's frame pose is outside the goal (0 inside)."""
        try:
            return float(self.sampler.satisfied_by(self._js.to_array(state)))
        except BaseException as e:  # noqa: BLE001 - must not propagate into OMPL
            self._callbacks.fail(e)
            return float("inf")

    def tick(self) -> None:
        """One goal-sampling attempt every `period` calls, until the sampler has enough."""
        if self.done:
            return
        self._count += 1
        if self._count % self._period:
            return
        self.sampler.attempt()
        self.done = self.sampler.enough()
