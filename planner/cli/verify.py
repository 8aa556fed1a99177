"""`planner verify`: audit a path, from this planner or any other, on the exact meshes."""

from __future__ import annotations

import argparse
import os
import sys
import time

from planner.cli._common import check_output_file, write_json
from planner.cli.problem_options import add_moveit_arguments, problem_input
from planner.collision import MotionCertification
from planner.errors import InvalidValue
from planner.io.path_file import read_path_file
from planner.io.problems import read_problem
from planner.model.robot import Robot
from planner.planning.settings import MotionCheckSettings
from planner.planning.verify import PathCertificate, certify_path, recheck_segments
from planner.world.world import World


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `verify` sub-command."""
    p = sub.add_parser(
        "verify",
        help="certify a path collision-free, segment by segment",
        description="Certify every segment of a path (joint_names + path JSON, as `planner "
        "plan --json` writes) with the certificate planning uses, on the exact meshes. Exit "
        "0 when every segment is certified, 1 when one is not, 2 for bad input.",
    )
    p.add_argument("scene", nargs="?", help="native scene YAML (see docs/scene-format.md)")
    p.add_argument("--path", required=True, metavar="PATH.json", help="the path to verify")
    p.add_argument("--json", metavar="OUT", help="write the verdict as JSON here")
    p.add_argument(
        "--independent",
        action="store_true",
        help="a second opinion instead: python-fcl at fine joint-space steps (--step)",
    )
    p.add_argument(
        "--step",
        type=float,
        default=0.005,
        help="[rad] joint-space step of --independent (default 0.005)",
    )
    add_moveit_arguments(
        p, request_help="moveit_msgs/MotionPlanRequest YAML (its group and start state; optional)"
    )
    p.set_defaults(run=run)


def _inputs(args: argparse.Namespace):
    """(robot, world, start, motion settings) of the problem the arguments name."""
    loaded = read_problem(problem_input(args))
    p = loaded.problem
    return p.robot, p.world, p.start, loaded.settings.motion


def certify(
    robot: Robot, world: World, path, motion: MotionCheckSettings, *, independent: bool, step: float
) -> PathCertificate:
    """The path's certificate (or, `independent`, python-fcl's re-check at `step`)."""
    if independent:
        if not step > 0:
            raise InvalidValue("--step", f"expected a positive step [rad], got {step:g}")
        return recheck_segments(robot, world, path, step=step)
    checker = motion.checker(robot, world)
    if not isinstance(checker, MotionCertification):
        raise InvalidValue(
            "collision backend",
            f"{checker.backend} does not certify motion: use coal, or --independent",
        )
    return certify_path(robot, path, checker, motion.certificate_rule)


def _timed(fn, *args, **kwargs):
    t = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t


def summary(cert: PathCertificate, seconds: float) -> str:
    """One line: how many segments are certified, and the first that is not."""
    n = len(cert.segments)
    how = (
        f"certificate, {cert.tolerance:g} m"
        if cert.method == "certificate"
        else f"python-fcl at {cert.tolerance:g} rad"
    )
    good = n - len(cert.failing)
    head = "certified" if cert.certified else "NOT certified"
    line = f"{head}: {good} of {n} segments ({how}; {seconds * 1e3:.0f} ms with set-up)"
    if cert.failing:
        s = cert.segments[cert.failing[0]]
        if s.collision is not None:
            pair = " - ".join(s.collision.pair) if s.collision.pair else "unnamed pair"
            line += f"; segment {s.index} collides at t = {s.collision.t:.4f} ({pair})"
        else:
            line += f"; segment {s.index}: {s.reason}"
    return line


def run(args: argparse.Namespace) -> int:
    """Run `planner verify`."""
    check_output_file(args.json, "--json")
    robot, world, start, motion = _inputs(args)
    path = read_path_file(args.path, robot, start)
    cert, seconds = _timed(
        certify, robot, world, path, motion, independent=args.independent, step=args.step
    )
    print(summary(cert, seconds))
    if args.json:
        data = cert.to_dict()
        data["joint_names"] = list(robot.joint_names)
        data["path_file"] = os.path.abspath(args.path)
        data["time"] = seconds
        write_json(args.json, data)
        print(f"wrote {args.json}", file=sys.stderr)
    return 0 if cert.certified else 1
