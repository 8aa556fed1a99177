"""Planning: `plan()` dispatches a problem to joint-space or constrained planning (one pipeline)."""

from planner.planning import registry  # noqa: F401 - fills the planner registry first
from planner.planning.dispatch import plan
from planner.planning.problem import JointGoal, Problem
from planner.planning.result import PlanResult, PlanStatus
from planner.planning.settings import (
    ConstrainedSettings,
    Exploration,
    MotionCheckSettings,
    PlanSettings,
    Projection,
    Space,
)
from planner.planning.verify import PathCheck, recheck_path

__all__ = [
    "ConstrainedSettings",
    "Exploration",
    "JointGoal",
    "MotionCheckSettings",
    "PathCheck",
    "PlanResult",
    "PlanSettings",
    "PlanStatus",
    "Problem",
    "Projection",
    "Space",
    "plan",
    "recheck_path",
]
