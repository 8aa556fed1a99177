"""Trajectories a controller can run: time parameterisation of certified paths, Cartesian paths.

- `planner.trajectory.limits`: joint velocity, acceleration and jerk limits, MoveIt scaling;
- `planner.trajectory.path`: the certified polyline with circular blends at its corners;
- `planner.trajectory.certify`: certifying the blends (conservative advancement on arcs);
- `planner.trajectory.timing`: time laws (time-optimal; jerk-limited with Ruckig);
- `planner.trajectory.trajectory`: the typed `Trajectory`, sampled at any time;
- `planner.trajectory.parameterize`: `time_parameterize(robot, path, limits)`;
- `planner.trajectory.result`: a `PlanResult` with its trajectory (`TimedPlanResult`);
- `planner.trajectory.cartesian`: straight-line paths of a frame, `plan_cartesian(...)`.
"""

from planner.trajectory.cartesian import (
    CartesianResult,
    CartesianSettings,
    CartesianStop,
    plan_cartesian,
)
from planner.trajectory.limits import JointLimitEntry, JointLimitsSpec, Limits, robot_limits
from planner.trajectory.parameterize import Method, TrajectorySettings, time_parameterize
from planner.trajectory.result import TimedPlanResult
from planner.trajectory.trajectory import CertificationReport, Trajectory, TrajectorySamples

__all__ = [
    "CartesianResult",
    "CartesianSettings",
    "CartesianStop",
    "CertificationReport",
    "JointLimitEntry",
    "JointLimitsSpec",
    "Limits",
    "Method",
    "TimedPlanResult",
    "Trajectory",
    "TrajectorySamples",
    "TrajectorySettings",
    "plan_cartesian",
    "robot_limits",
    "time_parameterize",
]
