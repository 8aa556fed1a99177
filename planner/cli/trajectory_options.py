"""Trajectory options shared by `planner plan` and `planner cartesian` (docs/trajectories.md).

`add_arguments(parser)` adds `--trajectory`, the limits and scaling options and the
outputs; `apply(args, problem, result)` time-parameterises a solved result's path and
returns it as a `TimedPlanResult` (whose JSON has a `trajectory`), writing the MoveIt
trajectory and the velocity plot on the way.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from typing import Any

from planner.collision import make_checker
from planner.errors import InvalidValue, PlannerWarning
from planner.io.joint_limits import read_joint_limits
from planner.io.moveit import write_robot_trajectory
from planner.io.problems import LoadedProblem
from planner.planning.problem import Problem
from planner.planning.result import PlanResult
from planner.trajectory import JointLimitsSpec, Method, TrajectorySettings, time_parameterize
from planner.trajectory.result import TimedPlanResult
from planner.trajectory.trajectory import DEFAULT_SAMPLE_DT, Trajectory


def _scaling(text: str) -> float:
    """Argparse type of a MoveIt scaling factor in (0, 1]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in (0, 1], got {text!r}") from None
    if not 0 < value <= 1:
        raise argparse.ArgumentTypeError(f"expected a number in (0, 1], got {text!r}")
    return value


def _seconds(text: str) -> float:
    """Argparse type of a positive time [s]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the trajectory options to a sub-command's parser."""
    g = parser.add_argument_group("trajectory (time parameterisation, docs/trajectories.md)")
    g.add_argument(
        "--trajectory",
        action="store_true",
        help="time-parameterise the path; the JSON gets a `trajectory`",
    )
    g.add_argument("--velocity-scaling", type=_scaling, metavar="F", help="(0, 1], default 1")
    g.add_argument("--acceleration-scaling", type=_scaling, metavar="F", help="(0, 1], default 1")
    g.add_argument("--joint-limits", metavar="FILE", help="MoveIt joint_limits.yaml")
    g.add_argument(
        "--sample-dt",
        type=_seconds,
        default=DEFAULT_SAMPLE_DT,
        metavar="S",
        help=f"[s] spacing of the trajectory points (default {DEFAULT_SAMPLE_DT:g})",
    )
    g.add_argument(
        "--jerk-limited",
        action="store_true",
        help="jerk-limited (Ruckig), stopping at every waypoint",
    )
    g.add_argument(
        "--max-deviation",
        type=float,
        metavar="RAD",
        help=f"[rad] largest blend deviation (default {TrajectorySettings.max_deviation:g})",
    )
    g.add_argument(
        "--moveit-trajectory", metavar="OUT", help="write a moveit_msgs/RobotTrajectory YAML"
    )
    g.add_argument("--velocity-plot", metavar="PNG", help="write joint velocities over time")


def wanted(args: argparse.Namespace) -> bool:
    """True if any option asks for a trajectory."""
    return bool(args.trajectory or args.moveit_trajectory or args.velocity_plot)


def limits_spec(args: argparse.Namespace, loaded: LoadedProblem | None = None) -> JointLimitsSpec:
    """Limits from the problem's files, `--joint-limits` and the flags (last wins).

    A scene's `limits:` block (`LoadedProblem.limits`), then the joint-limits file, then
    a MoveIt request's scaling factors (`LoadedProblem.scaling`), then
    `--velocity-scaling` / `--acceleration-scaling`.
    """
    spec = loaded.limits if loaded is not None else JointLimitsSpec()
    if args.joint_limits:
        spec = spec.merged(read_joint_limits(args.joint_limits))
    if loaded is not None:
        spec = spec.merged(loaded.scaling)
    flags = JointLimitsSpec(
        velocity_scaling=args.velocity_scaling, acceleration_scaling=args.acceleration_scaling
    )
    return spec.merged(flags)


def settings_from_args(args: argparse.Namespace) -> TrajectorySettings:
    """`TrajectorySettings` from the flags."""
    kwargs: dict[str, Any] = {
        "method": Method.JERK_LIMITED if args.jerk_limited else Method.TIME_OPTIMAL
    }
    if args.max_deviation is not None:
        if not args.max_deviation >= 0:
            raise InvalidValue("--max-deviation", f"must be >= 0 [rad], got {args.max_deviation}")
        kwargs["max_deviation"] = args.max_deviation
    return TrajectorySettings(**kwargs)


def parameterize(
    args: argparse.Namespace, problem: Problem, path, loaded: LoadedProblem | None = None
) -> Trajectory:
    """Time-parameterise `path` in `problem`'s world; warnings become one stderr line each.

    `loaded`: the problem as read, for the limits its files give (`limits_spec`).
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PlannerWarning)
        traj = time_parameterize(
            problem.robot,
            path,
            limits_spec(args, loaded),
            checker=make_checker(problem.robot, problem.world),
            settings=settings_from_args(args),
        )
    for w in caught:
        print(f"planner {args.command}: warning: {w.message}", file=sys.stderr)
    return traj


def write_outputs(args: argparse.Namespace, traj: Trajectory) -> None:
    """The MoveIt trajectory and the velocity plot, if asked for; one line about the trajectory."""
    c = traj.certification
    print(
        f"trajectory: {traj.duration:.3f} s ({traj.method}), {c.arcs} certified blends, "
        f"{c.stops} stops, computed in {traj.computation_time * 1e3:.1f} ms"
    )
    if args.moveit_trajectory:
        write_robot_trajectory(args.moveit_trajectory, traj, sample_dt=args.sample_dt)
        print(f"wrote {args.moveit_trajectory}", file=sys.stderr)
    if args.velocity_plot:
        from planner.viz.plots import save_velocity_plot  # the viewer only for a plot

        save_velocity_plot(traj, args.velocity_plot)
        print(f"wrote {args.velocity_plot}", file=sys.stderr)


def apply(args: argparse.Namespace, loaded: LoadedProblem, result: PlanResult) -> PlanResult:
    """`result` with its trajectory when one is asked for and the path is solved."""
    problem = loaded.problem
    if not wanted(args) or not result.solved:
        return result
    if problem.constraints and not args.jerk_limited and args.max_deviation != 0:
        print(
            f"planner {args.command}: warning: blends may leave the task-space constraints by "
            "up to their deviation; --max-deviation 0 or --jerk-limited keep them exactly",
            file=sys.stderr,
        )
    traj = parameterize(args, problem, result.path, loaded)
    write_outputs(args, traj)
    return TimedPlanResult.of(result, traj, args.sample_dt)


__all__ = ["add_arguments", "apply", "limits_spec", "parameterize", "settings_from_args", "wanted"]
