"""`planner cartesian`: move a frame along straight lines through poses (docs/trajectories.md)."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from dataclasses import replace

import numpy as np

from planner.cli import trajectory_options
from planner.collision.padding import geometry_report
from planner.errors import InvalidValue, ResultFileError
from planner.io.problems import read_problem
from planner.model.spatial import pose_from_xyz_quat
from planner.planning.problem import JointGoal, Problem
from planner.trajectory.cartesian import CartesianResult, CartesianSettings, plan_cartesian
from planner.viz import load_result_file, path_from_result, save_html


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `cartesian` sub-command."""
    p = sub.add_parser(
        "cartesian",
        help="move a frame along straight lines through poses",
        description="Move FRAME from its pose at the scene's start (or --start-from) along "
        "straight lines through the --waypoint poses: position linear, orientation by slerp. "
        "The scene's goal is ignored. Exit 0 when the whole line is achieved, 1 when only "
        "part of it is (the JSON holds that part and its `fraction`), 2 for bad input.",
    )
    p.add_argument("scene", help="native scene YAML (robot, obstacles, start)")
    p.add_argument("--frame", help="the frame that follows the line (default: the tip frame)")
    p.add_argument(
        "--waypoint",
        action="append",
        nargs=7,
        type=float,
        metavar=("X", "Y", "Z", "QX", "QY", "QZ", "QW"),
        required=True,
        help="a pose to pass through: position [m], quaternion (x, y, z, w); repeat in order",
    )
    p.add_argument(
        "--max-step",
        type=float,
        metavar="M",
        help=f"[m] largest frame motion per step (default {CartesianSettings.max_step:g})",
    )
    p.add_argument(
        "--start-from",
        metavar="RESULT.json",
        help="start at the last configuration of a `planner plan --json` result",
    )
    p.add_argument("--json", metavar="OUT", help="write the result as JSON here")
    p.add_argument("--html", metavar="OUT", help="write a self-contained HTML playback here")
    trajectory_options.add_arguments(p)
    p.set_defaults(run=run)


def _start(args: argparse.Namespace, problem: Problem) -> np.ndarray:
    """The scene's start, or the last configuration of the `--start-from` result."""
    if not args.start_from:
        return problem.start
    result = load_result_file(args.start_from)
    try:
        path = path_from_result(result, problem.robot)
    except InvalidValue as e:
        raise ResultFileError(args.start_from, str(e)) from None
    if path is None:
        raise ResultFileError(args.start_from, "holds no path (not solved)")
    return path[-1]


def _waypoints(args: argparse.Namespace) -> list[np.ndarray]:
    """The --waypoint poses as T (4, 4)."""
    out = []
    for i, w in enumerate(args.waypoint):
        if not all(math.isfinite(v) for v in w):
            raise InvalidValue(f"--waypoint {i + 1}", f"non-finite value in {w}")
        out.append(pose_from_xyz_quat(w[:3], w[3:]))
    return out


def summary_line(result: CartesianResult) -> str:
    """One human-readable line about a Cartesian result."""
    how = "complete" if result.complete else f"stopped by {result.stop.value}"
    return (
        f"cartesian path {how}: fraction {result.fraction:.4f}, {result.steps} steps, "
        f"line deviation {result.max_line_deviation * 1e3:.3f} mm, orientation deviation "
        f"{result.max_orientation_deviation:.2e} rad, {result.planning_time * 1e3:.1f} ms"
    )


def run(args: argparse.Namespace) -> int:
    """Run `planner cartesian`."""
    loaded = read_problem(args.scene, format="scene")
    problem = loaded.problem
    if args.max_step is not None and not (0 < args.max_step < math.inf):
        raise InvalidValue("--max-step", f"must be a positive length [m], got {args.max_step}")
    settings = CartesianSettings(
        **({"max_step": args.max_step} if args.max_step is not None else {})
    )
    frame = args.frame or problem.robot.tip_frame
    result = plan_cartesian(
        problem.robot,
        problem.world,
        _start(args, problem),
        frame,
        _waypoints(args),
        settings=settings,
    )
    print(summary_line(result))
    data = result.to_dict()
    data["problem"] = problem.name
    data["collision"] = geometry_report(problem.robot)
    shown: dict = {"path": data["path"], "joint_names": data["joint_names"]}
    if trajectory_options.wanted(args) and len(result.path) > 1:
        traj = trajectory_options.parameterize(args, problem, result.path, loaded)
        trajectory_options.write_outputs(args, traj)
        data["trajectory"] = traj.to_dict(args.sample_dt)
        shown["trajectory"] = data["trajectory"]
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(data, f, indent=2)
            f.write("\n")
    if args.html:  # the scene's goal is not this motion's: show the path's ends instead
        shown_problem = replace(problem, start=result.path[0], goal=JointGoal(result.path[-1]))
        save_html(shown_problem, shown, args.html)
        print(f"wrote {args.html}", file=sys.stderr)
    return 0 if result.complete else 1
