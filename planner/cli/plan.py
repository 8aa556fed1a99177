"""`planner plan`: plan one problem from a native scene or from MoveIt scene + request files."""

from __future__ import annotations

import argparse
import os
import sys

from planner.cli import trajectory_options
from planner.cli._common import check_output_file, write_json
from planner.collision.padding import geometry_report
from planner.errors import InvalidValue
from planner.io.moveit import (
    problem_from_moveit,
    read_motion_plan_request,
    read_planning_scene,
    request_settings,
    robot_for_request,
)
from planner.io.scene import load_scene, plan_settings
from planner.planning import plan
from planner.viz import save_html

# Files `planner plan` may write: each is checked before planning, so a bad path loses no result.
OUTPUT_OPTIONS = ("--json", "--html", "--moveit-trajectory", "--velocity-plot")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `plan` sub-command."""
    p = sub.add_parser(
        "plan",
        help="plan a collision-free path",
        description="Plan a collision-free path for a native scene, or for a MoveIt "
        "PlanningScene + MotionPlanRequest pair (with --urdf).",
    )
    p.add_argument("scene", nargs="?", help="native scene YAML (see docs/scene-format.md)")
    p.add_argument("--planner", help="planner name (default: the scene's, else RRTConnect)")
    p.add_argument(
        "--time-limit",
        type=float,
        help="[s] planning time limit (default: the scene's or the request's, else 10; "
        "inf: until found)",
    )
    p.add_argument("--seed", type=int, help="random seed (default 0); same seed, same path")
    p.add_argument(
        "--json", metavar="OUT", help="write the result as JSON here (missing folders are made)"
    )
    p.add_argument(
        "--html",
        metavar="OUT",
        help="write a self-contained HTML playback here (missing folders are made)",
    )
    p.add_argument("--no-simplify", action="store_true", help="return the raw verified path")
    p.add_argument("--backend", choices=["coal", "python-fcl"], help="collision backend")
    m = p.add_argument_group("MoveIt input (instead of SCENE)")
    m.add_argument("--urdf", help="robot URDF")
    m.add_argument("--srdf", help="robot SRDF")
    m.add_argument("--group", help="planning group (default: the request's group_name)")
    m.add_argument("--package-dir", action="append", default=[], help="folder for package:// URIs")
    m.add_argument("--moveit-scene", help="moveit_msgs/PlanningScene YAML")
    m.add_argument("--moveit-request", help="moveit_msgs/MotionPlanRequest YAML")
    p.set_defaults(run=run)
    trajectory_options.add_arguments(p)


def load_problem(args: argparse.Namespace):
    """(problem, PlanSettings) from the parsed arguments."""
    if args.scene and (args.urdf or args.moveit_scene or args.moveit_request):
        raise InvalidValue(
            "arguments", "give either SCENE or --urdf/--moveit-scene/--moveit-request"
        )
    if args.scene:
        spec = load_scene(args.scene)
        settings = plan_settings(
            spec,
            planner=args.planner,
            time_limit=args.time_limit,
            seed=args.seed,
            simplify=False if args.no_simplify else None,
            backend=args.backend,
        )
        return spec.problem, settings
    if not (args.urdf and args.moveit_scene and args.moveit_request):
        raise InvalidValue(
            "arguments", "need SCENE, or all of --urdf, --moveit-scene and --moveit-request"
        )

    request = read_motion_plan_request(args.moveit_request)
    scene = read_planning_scene(args.moveit_scene)
    robot = robot_for_request(
        request, args.urdf, args.srdf, group=args.group, package_dirs=args.package_dir
    )
    problem = problem_from_moveit(robot, scene, request, name=os.path.basename(args.moveit_request))
    settings = request_settings(
        request,
        planner=args.planner,
        time_limit=args.time_limit,
        seed=args.seed,
        simplify=not args.no_simplify,
        backend=args.backend,
        timed=trajectory_options.wanted(args),
    )
    return problem, settings


def summary_line(result) -> str:
    """One human-readable line about a result."""
    if not result.solved:
        return f"no path: {result.message} ({result.planner}, seed {result.seed})"
    return (
        f"solved in {result.planning_time * 1e3:.1f} ms ({result.planner}, seed {result.seed}): "
        f"{len(result.path)} waypoints, length {result.path_length:.3f} rad, "
        f"{result.validity_checks} collision checks; "
        f"simplified in {result.simplify_time * 1e3:.1f} ms"
    )


def run(args: argparse.Namespace) -> int:
    """Run `planner plan`."""
    for option in OUTPUT_OPTIONS:
        check_output_file(getattr(args, option[2:].replace("-", "_"), None), option)
    problem, settings = load_problem(args)
    result = plan(problem, settings)
    print(summary_line(result))
    result = trajectory_options.apply(args, problem, result)
    if args.json:
        data = result.to_dict()
        data["problem"] = problem.name
        data["collision"] = geometry_report(problem.robot)
        write_json(args.json, data)
    if args.html:
        save_html(problem, result, args.html)
        print(f"wrote {args.html}", file=sys.stderr)
    return 0 if result.solved else 1
