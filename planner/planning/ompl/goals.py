"""The goal region of a pose goal: configurations from a goal sampler, handed to OMPL one by one."""

from __future__ import annotations

import ompl.base as ob

from planner.planning.ompl.callbacks import Callbacks
from planner.planning.ompl.spaces import JointSpace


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


__all__ = ["SampledGoalRegion"]
