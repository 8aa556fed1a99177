"""`planner ik`: IK for one frame pose (or one solution per IK family), or for a targets file.

With `--targets FILE` one process solves every pose of the file, each from the mid-range
seed, and `--json OUT` gets one result per target, in order.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from typing import Any

import numpy as np

from planner.cli._common import check_output_file, write_json
from planner.errors import InvalidValue, NoIkSolution
from planner.io.ik_targets import read_ik_targets
from planner.kinematics.families import FamilySampler, FamilySettings
from planner.kinematics.ik import METHODS, IkSettings, IkSolver, make_method
from planner.kinematics.workspace import check_reachable
from planner.model.robot import Robot
from planner.model.spatial import pose_from_xyz_quat


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `ik` sub-command."""
    p = sub.add_parser(
        "ik",
        help="joint configurations that put a frame at a pose",
        description="Solve inverse kinematics for a frame pose (world frame), or for every "
        'pose of --targets FILE ({"targets": [{"xyz": [x, y, z], "quat": [qx, qy, qz, qw]}, '
        "...]}) with one result per target in --json OUT. Exit code 1 when no solution is "
        "found (a single pose), 2 on bad input.",
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--robot", help="example-robot-data robot name (panda, xarm7, ...)")
    src.add_argument("--urdf", help="robot URDF")
    p.add_argument("--srdf", help="robot SRDF (with --urdf)")
    p.add_argument("--group", help="planning group (default: the robot's)")
    p.add_argument("--package-dir", action="append", default=[], help="folder for package:// URIs")
    p.add_argument("--frame", required=True, help="the frame to place, e.g. panda_link8")
    p.add_argument("--xyz", type=float, nargs=3, metavar=("X", "Y", "Z"), help="[m]")
    p.add_argument(
        "--quat",
        type=float,
        nargs=4,
        metavar=("QX", "QY", "QZ", "QW"),
        help="orientation as a unit quaternion (normalised here)",
    )
    p.add_argument(
        "--targets",
        metavar="TARGETS.json",
        help="solve every pose of this file (instead of --xyz/--quat); needs --json",
    )
    p.add_argument("--method", default="dls", help=f"one of {', '.join(METHODS)} (default dls)")
    p.add_argument("--families", action="store_true", help="one solution per IK family")
    p.add_argument("--position-only", action="store_true", help="ignore the orientation")
    p.add_argument("--tolerance", type=float, default=1e-5, help="on |e| [m, rad] (default 1e-5)")
    p.add_argument(
        "--time-budget", type=float, default=0.05, help="[s] per solve, per target (default 0.05)"
    )
    p.add_argument(
        "--iteration-budget",
        type=int,
        metavar="N",
        help="also stop a solve after N iterations, restarts included: the same bound on "
        "every machine (default: none)",
    )
    p.add_argument("--samples", type=int, default=32, help="IK seeds for --families (default 32)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--json",
        metavar="OUT",
        help="write joint_names and solutions (with --targets: results, one per target) as "
        "JSON here (missing folders are made)",
    )
    p.set_defaults(run=run)


def _robot(args: argparse.Namespace):
    if args.robot:
        if args.srdf:
            raise InvalidValue("arguments", "--srdf goes with --urdf, not --robot")
        return (
            Robot.from_name(args.robot, group=args.group)
            if args.group
            else Robot.from_name(args.robot)
        )
    return Robot(args.urdf, args.srdf, group=args.group, package_dirs=args.package_dir)


def run(args: argparse.Namespace) -> int:
    """Run `planner ik`."""
    check_output_file(args.json, "--json")
    if not (args.tolerance > 0 and args.time_budget > 0 and args.samples > 0):
        raise InvalidValue("arguments", "--tolerance, --time-budget and --samples must be positive")
    if args.targets is not None:
        if args.xyz is not None or args.quat is not None or args.families:
            raise InvalidValue("arguments", "--targets goes without --xyz, --quat, --families")
        if not args.json:
            raise InvalidValue("arguments", "--targets needs --json OUT for the results")
    elif args.xyz is None or args.quat is None:
        raise InvalidValue("arguments", "give --xyz and --quat, or --targets FILE")
    if args.iteration_budget is not None and args.iteration_budget < 1:
        raise InvalidValue("--iteration-budget", f"must be positive, got {args.iteration_budget}")
    robot = _robot(args)
    robot.frame_id(args.frame)  # FrameNotFound lists the links
    settings = IkSettings(
        method=args.method,
        tolerance=args.tolerance,
        time_budget=args.time_budget,
        iteration_budget=args.iteration_budget,
        position_only=args.position_only,
        seed=args.seed,
    )
    make_method(args.method, robot, settings)  # IkMethodNotFound lists the methods
    if args.targets is not None:
        return _run_targets(args, robot, settings)
    T = pose_from_xyz_quat(args.xyz, args.quat)
    check_reachable(robot, args.frame, T[:3, 3], slack=args.tolerance)
    target = T[:3, 3] if args.position_only else T
    solutions: list[dict] = []
    if args.families:
        fs = FamilySettings(
            samples=args.samples, ik=replace(settings, restarts=False), seed=args.seed
        )
        result = FamilySampler(robot, args.frame, fs).sample(target)
        for f in result.families:
            solutions.append({"q": [float(v) for v in f.representative], "family": f.id})
        error = np.inf
    else:
        res = IkSolver(robot, args.frame, settings).solve(target)
        error = res.error
        if res.solved:
            solutions.append({"q": [float(v) for v in res.q], "family": None})
    if args.json:
        write_json(
            args.json,
            {
                "joint_names": robot.joint_names,
                "frame": args.frame,
                "method": args.method,
                "solutions": solutions,
            },
        )
    if not solutions:
        raise NoIkSolution(
            args.frame, float(error), args.tolerance, args.time_budget, args.iteration_budget
        )
    for s in solutions:
        fam = "" if s["family"] is None else f"family {s['family']}: "
        print(fam + " ".join(f"{v:.6f}" for v in s["q"]))
    return 0


def _run_targets(args: argparse.Namespace, robot: Robot, settings: IkSettings) -> int:
    """Every target of the file, one solve each from the mid-range seed, in one process."""
    poses = read_ik_targets(args.targets)
    solver = IkSolver(robot, args.frame, settings)
    results: list[dict[str, Any]] = []
    for T in poses:
        res = solver.solve(T[:3, 3] if args.position_only else T)
        results.append(
            {
                "solved": bool(res.solved),
                "q": [float(v) for v in res.q],
                "time": res.time,
                "iterations": res.iterations,
                "error": res.error,
            }
        )
    write_json(
        args.json,
        {
            "joint_names": robot.joint_names,
            "frame": args.frame,
            "method": args.method,
            "tolerance": args.tolerance,
            "time_budget": args.time_budget,
            "results": results,
        },
    )
    solved = sum(r["solved"] for r in results)
    times = np.array([r["time"] for r in results]) if results else np.zeros(1)
    print(
        f"{solved}/{len(results)} solved; mean {times.mean() * 1e3:.3f} ms, "
        f"median {np.median(times) * 1e3:.3f} ms per target"
    )
    return 0
