"""`planner plan`: plan one problem from a native scene or from MoveIt scene + request files."""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Any

from planner.errors import InvalidValue
from planner.io.moveit import (
    locked_from_request,
    problem_from_moveit,
    read_motion_plan_request,
    read_planning_scene,
)
from planner.io.scene import load_scene, plan_settings
from planner.model.robot import Robot
from planner.model.urdf import read_urdf
from planner.planning import MotionCheckSettings, PlanSettings, plan
from planner.viz import save_html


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
    p.add_argument("--time-limit", type=float, help="[s] planning time limit (default 10)")
    p.add_argument("--seed", type=int, help="random seed (default 0); same seed, same path")
    p.add_argument("--json", metavar="OUT", help="write the result as JSON here")
    p.add_argument("--html", metavar="OUT", help="write a self-contained HTML playback here")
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
    group = args.group or request.group
    robot = Robot(
        args.urdf,
        args.srdf,
        group=group,
        locked=_locked_outside_group(args, request, locked_from_request(request)),
        package_dirs=args.package_dir,
    )
    problem = problem_from_moveit(robot, scene, request, name=os.path.basename(args.moveit_request))
    settings = PlanSettings(
        planner=args.planner or "RRTConnect",
        time_limit=args.time_limit if args.time_limit is not None else 10.0,
        seed=args.seed if args.seed is not None else 0,
        simplify=not args.no_simplify,
        motion=MotionCheckSettings(backend=args.backend or "coal"),
    )
    return problem, settings


def _locked_outside_group(args, request, values: dict[str, float]) -> dict[str, float]:
    """The request's start values of movable joints (the robot keeps the ones outside the group)."""
    info = read_urdf(args.urdf, [])
    movable = {
        n for n, j in info.joints.items() if j.type in ("revolute", "continuous", "prismatic")
    }
    return {n: v for n, v in values.items() if n in movable}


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


def write_json(path: str, data: dict[str, Any]) -> None:
    """Write `data` as indented JSON (creating folders as needed)."""
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        json.dump(data, f, indent=2)
        f.write("\n")


def run(args: argparse.Namespace) -> int:
    """Run `planner plan`."""
    problem, settings = load_problem(args)
    result = plan(problem, settings)
    print(summary_line(result))
    if args.json:
        data = result.to_dict()
        data["problem"] = problem.name
        write_json(args.json, data)
    if args.html:
        save_html(problem, result, args.html)
        print(f"wrote {args.html}", file=sys.stderr)
    return 0 if result.solved else 1
