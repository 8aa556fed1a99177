"""One OMPL `SimpleSetup` with our callbacks: planner, set-up, a timed solve, graph size, release.

Joint-space planning, segment repair and constrained planning all solve through this
block, so OMPL's failures become `PlannerFailure` the same way everywhere and every
set-up lets go of its OMPL objects the same way.
"""

from __future__ import annotations

import ompl.base as ob
import ompl.geometric as og

from planner.errors import PlannerFailure
from planner.planning.ompl.callbacks import Callbacks
from planner.planning.ompl.seed import ompl_log_level
from planner.planning.planners import PlannerSettings, allocate, planner_spec
from planner.planning.result import GraphSize


class OmplSetup:
    """A `SimpleSetup` on space information `si`, solved with one planner under a time limit.

    `release` (called by `close`) is given the objects built on our side (motion
    validator, constraint) so that their links back to Python are cut on close: some
    planners keep their space information alive in reference cycles of their own (BIT*
    does), and such a leak then holds a few OMPL objects, not the collision checker.
    """

    def __init__(self, ss: og.SimpleSetup, si: ob.SpaceInformation, callbacks: Callbacks):
        self.ss = ss
        self.si = si
        self.callbacks = callbacks
        self.planner = None
        self.planner_name = ""
        self._keep: list = []  # objects OMPL holds by reference only
        self._release: list = []

    def keep(self, *objects) -> None:
        """Hold Python references to objects OMPL uses but does not own."""
        self._keep.extend(objects)

    def on_close(self, release) -> None:
        """Call `release()` on close (cuts links from OMPL objects back to Python)."""
        self._release.append(release)

    def set_planner(self, name: str, settings: PlannerSettings | None = None):
        """Allocate planner `name` with `settings` and set it (not yet set up)."""
        self.planner = allocate(name, self.si, settings)
        self.planner_name = name
        self.ss.setPlanner(self.planner)
        return self.planner

    def setup(self) -> None:
        """`SimpleSetup.setup()`; OMPL's errors become `PlannerFailure`.

        Call it before anything else can fail: some planners crash if destroyed un-setup.
        """
        try:
            with ompl_log_level():
                self.ss.setup()
        except RuntimeError as e:
            raise PlannerFailure(self.planner_name, str(e)) from None

    def solve(self, time_limit: float) -> bool:
        """Solve for up to `time_limit` [s]; True if an exact solution was found.

        An exception raised in one of our callbacks is re-raised here, first.
        """
        ptc = ob.timedPlannerTerminationCondition(max(float(time_limit), 1e-3))
        self.callbacks.ptc = ptc
        try:
            with ompl_log_level():
                self.ss.solve(ptc)
        except RuntimeError as e:
            self.callbacks.raise_pending()
            raise PlannerFailure(self.planner_name, str(e)) from None
        finally:
            self.callbacks.tick = None
            self.callbacks.exhausted = None
        self.callbacks.raise_pending()
        return bool(self.ss.haveExactSolutionPath())

    def simplify(self, time_limit: float) -> None:
        """OMPL's own simplifier on the solution path, in place, for up to `time_limit` [s]."""
        ptc = ob.timedPlannerTerminationCondition(max(float(time_limit), 1e-3))
        self.callbacks.ptc = ptc
        try:
            with ompl_log_level():
                self.ss.getPathSimplifier().simplify(self.ss.getSolutionPath(), ptc)
        except RuntimeError:
            self.callbacks.raise_pending()
        self.callbacks.raise_pending()

    def graph_size(self) -> GraphSize:
        """States and motions of the planner's graph (empty where `PlannerSpec.graph` is False)."""
        if self.planner is None or not planner_spec(self.planner_name).graph:
            return GraphSize()
        graph = ob.PlannerData(self.si)
        self.planner.getPlannerData(graph)
        return GraphSize(graph.numVertices(), graph.numEdges())

    def solution(self) -> og.PathGeometric:
        """The solution path (after a successful `solve`)."""
        return self.ss.getSolutionPath()

    def close(self) -> None:
        """Let go of the OMPL objects, and cut their links back to Python."""
        if self.ss is not None:
            try:
                self.ss.clear()
            except RuntimeError:
                pass
        for release in self._release:
            release()
        self.callbacks.ptc = None
        self.callbacks.tick = None
        self.callbacks.exhausted = None
        self.ss = self.si = self.planner = None
        self._keep.clear()
        self._release.clear()


__all__ = ["OmplSetup"]
