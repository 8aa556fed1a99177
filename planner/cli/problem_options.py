"""The options naming a problem, shared by the commands that read one: SCENE or MoveIt files."""

from __future__ import annotations

import argparse

from planner.errors import InvalidValue
from planner.io.problems import ProblemInput


def add_moveit_arguments(p: argparse.ArgumentParser, *, request_help: str) -> None:
    """The MoveIt input group (instead of a native SCENE): URDF, SRDF, scene, request."""
    m = p.add_argument_group("MoveIt input (instead of SCENE)")
    m.add_argument("--urdf", help="robot URDF")
    m.add_argument("--srdf", help="robot SRDF")
    m.add_argument("--group", help="planning group (default: the request's group_name)")
    m.add_argument("--package-dir", action="append", default=[], help="folder for package:// URIs")
    m.add_argument("--moveit-scene", help="moveit_msgs/PlanningScene YAML")
    m.add_argument("--moveit-request", help=request_help)


def problem_input(args: argparse.Namespace) -> ProblemInput:
    """What the arguments name: a scene file, or MoveIt files with the robot's."""
    if args.scene and (args.urdf or args.moveit_scene or args.moveit_request):
        raise InvalidValue(
            "arguments", "give either SCENE or --urdf/--moveit-scene/--moveit-request"
        )
    return ProblemInput(
        scene=args.scene or args.moveit_scene,
        request=args.moveit_request,
        urdf=args.urdf,
        srdf=args.srdf,
        group=args.group,
        package_dirs=tuple(args.package_dir),
    )
