"""Callbacks handed to OMPL, which never raise.

An exception in a Python callback can abort the whole process with some planners (with
OMPL 2.0.1's PRM, "terminate called without an active exception"): each callback records
the exception, stops the planner, and
`Callbacks.raise_pending()` re-raises it after `solve()` returns.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import ompl.base as ob


class Callbacks:
    """Holds the first exception raised inside an OMPL callback and stops the planner."""

    def __init__(self):
        self.error: BaseException | None = None
        self.ptc: ob.PlannerTerminationCondition | None = None
        self.tick: Callable[[], None] | None = None  # background work between checks
        self.exhausted: Callable[[], bool] | None = None  # True: a work budget is spent, stop

    def between_checks(self) -> None:
        """Run the background work, and stop the planner once its work budget is spent."""
        if self.tick is not None:
            self.tick()
        if self.exhausted is not None and self.ptc is not None and self.exhausted():
            self.ptc.terminate()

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


def validity_function(
    to_array: Callable[[object], np.ndarray],
    is_valid: Callable[[np.ndarray], bool],
    callbacks: Callbacks,
) -> Callable:
    """A state validity function for OMPL that never raises: `is_valid(to_array(state))`."""

    def valid(state) -> bool:
        try:
            callbacks.between_checks()
            return bool(is_valid(to_array(state)))
        except BaseException as e:  # noqa: BLE001 - must not propagate into OMPL
            callbacks.fail(e)
            return False

    return valid


class MotionValidator(ob.MotionValidator):
    """OMPL motion validator backed by a segment check `check(qa, qb) -> bool`."""

    def __init__(
        self,
        si: ob.SpaceInformation,
        to_array: Callable[[object], np.ndarray],
        segments,
        callbacks: Callbacks,
    ):
        super().__init__(si)
        self._to_array = to_array
        self.segments = segments  # has .check(qa, qb)
        self._callbacks: Callbacks | None = callbacks

    def checkMotion(self, s1, s2, *args) -> bool:  # noqa: N802 - OMPL's name
        """True if the straight motion s1 -> s2 is valid (s1 assumed valid; False once released)."""
        callbacks = self._callbacks
        if callbacks is None:
            return False
        try:
            callbacks.between_checks()
            return bool(self.segments.check(self._to_array(s1), self._to_array(s2)))
        except BaseException as e:  # noqa: BLE001 - must not propagate into OMPL
            callbacks.fail(e)
            return False

    def release(self) -> None:
        """Cut the links back to Python (the checker, the callbacks): OMPL may outlive us."""
        self.segments = None
        self._callbacks = None


__all__ = ["Callbacks", "MotionValidator", "validity_function"]
