"""An OMPL set-up in joint space: the robot's state space, our validity and motion checks."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import ompl.geometric as og

from planner.planning.ompl.callbacks import Callbacks, MotionValidator, validity_function
from planner.planning.ompl.setup import OmplSetup
from planner.planning.ompl.spaces import JointSpace
from planner.planning.planners import RRTConnectSettings


class JointSpaceSetup(OmplSetup):
    """`SimpleSetup` over a `JointSpace`: states checked by `is_valid`, motions by `segments`.

    `segments.check(qa, qb)` decides every motion OMPL asks about (bisection order at
    the planning step, or certified); the validator is released on close.
    """

    def __init__(
        self,
        js: JointSpace,
        is_valid: Callable[[np.ndarray], bool],
        segments,
    ):
        callbacks = Callbacks()
        ss = og.SimpleSetup(js.space)
        si = ss.getSpaceInformation()
        super().__init__(ss, si, callbacks)
        self.js: JointSpace | None = js
        ss.setStateValidityChecker(validity_function(js.to_array, is_valid, callbacks))
        validator = MotionValidator(si, js.to_array, segments, callbacks)
        self.motion_validator: MotionValidator | None = validator
        si.setMotionValidator(validator)
        si.setup()
        self.on_close(validator.release)

    def _space(self) -> JointSpace:
        if self.js is None:
            raise RuntimeError("the OMPL setup is closed")
        return self.js

    def set_start(self, q: np.ndarray) -> None:
        """The start configuration (dof,)."""
        state = self._space().new_state(q)
        self.keep(state)
        self.ss.setStartState(state)

    def set_goal_configuration(self, q: np.ndarray) -> None:
        """A single goal configuration (dof,)."""
        state = self._space().new_state(q)
        self.keep(state)
        self.ss.setGoalState(state)

    def set_goal(self, goal) -> None:
        """A goal object (e.g. `SampledGoalRegion`)."""
        self.keep(goal)
        self.ss.setGoal(goal)

    def path(self) -> np.ndarray:
        """The solution path as (N, dof)."""
        return self._space().path_to_array(self.solution())

    def close(self) -> None:
        """Release as `OmplSetup.close`; the motion validator and the space go too."""
        super().close()
        self.motion_validator = None
        self.js = None


def plan_segment(
    js: JointSpace,
    is_valid: Callable[[np.ndarray], bool],
    segments,
    qa: np.ndarray,
    qb: np.ndarray,
    time_limit: float,
    *,
    range: float | None = None,  # noqa: A002 - RRT-Connect's name for it
) -> np.ndarray | None:
    """A path qa -> qb (N, dof) by RRT-Connect with motions checked by `segments`, or None.

    `range` [rad] the longest extension (None: OMPL's default).
    """
    setup = JointSpaceSetup(js, is_valid, segments)
    try:
        setup.set_start(qa)
        setup.set_goal_configuration(qb)
        setup.set_planner("RRTConnect", RRTConnectSettings(range=range))
        setup.setup()
        if not setup.solve(time_limit):
            return None
        sub = setup.path()
    finally:
        setup.close()
    sub[0], sub[-1] = qa, qb
    return sub


__all__ = ["JointSpaceSetup", "plan_segment"]
