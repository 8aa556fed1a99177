"""Task-space constraints: one class per file on one base (`compute_error`, `compute_jacobian`)."""

from __future__ import annotations

from planner.constraints.axis import AxisConstraint
from planner.constraints.base import Constraint
from planner.constraints.function import FunctionConstraint
from planner.constraints.line import LineConstraint
from planner.constraints.orientation import OrientationConstraint
from planner.constraints.plane import PlaneConstraint
from planner.constraints.point import PointConstraint
from planner.constraints.regions import BallRegion, BoxRegion, Equality, Region
from planner.constraints.relative_pose import RelativePoseConstraint
from planner.constraints.stack import StackedConstraint
from planner.constraints.tsr import TsrConstraint
from planner.kinematics.kinematics import Kinematics

__all__ = [
    "AxisConstraint",
    "BallRegion",
    "BoxRegion",
    "Constraint",
    "Equality",
    "FunctionConstraint",
    "Kinematics",
    "LineConstraint",
    "OrientationConstraint",
    "PlaneConstraint",
    "PointConstraint",
    "Region",
    "RelativePoseConstraint",
    "StackedConstraint",
    "TsrConstraint",
]
