"""`planner plan`: plan one problem from a native scene or from MoveIt scene + request files."""

from __future__ import annotations

import argparse
import sys

from planner.cli import first_run, trajectory_options
from planner.cli._common import check_output_file, write_json
from planner.cli.problem_options import add_moveit_arguments, problem_input
from planner.collision.padding import geometry_report
from planner.errors import InvalidValue
from planner.io.problems import LoadedProblem, Overrides, read_problem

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
        "--check-budget",
        type=int,
        metavar="N",
        help="stop planning after N collision checks: the same limit on every machine "
        "(default: the scene's, else none)",
    )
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
    add_moveit_arguments(p, request_help="moveit_msgs/MotionPlanRequest YAML")
    p.set_defaults(run=run)
    trajectory_options.add_arguments(p)


def load_problem(args: argparse.Namespace) -> LoadedProblem:
    """The problem and settings the arguments name (`planner.io.read_problem`)."""
    overrides = Overrides(
        planner=args.planner,
        time_limit=args.time_limit,
        seed=args.seed,
        simplify=False if args.no_simplify else None,
        check_budget=args.check_budget,
        backend=args.backend,
        timed=trajectory_options.wanted(args),
    )
    loaded = read_problem(problem_input(args), overrides)
    if not loaded.has_goal:
        raise InvalidValue(
            "arguments", "need SCENE, or all of --urdf, --moveit-scene and --moveit-request"
        )
    return loaded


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
    loaded = load_problem(args)
    problem = loaded.problem
    result = first_run.plan_first_run(problem, loaded.settings, args.argv)
    print(summary_line(result))
    result = trajectory_options.apply(args, loaded, result)
    if args.json:
        data = result.to_dict()
        data["problem"] = problem.name
        data["collision"] = geometry_report(problem.robot)
        write_json(args.json, data)
    if args.html:
        from planner.viz import save_html  # the viewer (meshcat) only for --html

        save_html(problem, result, args.html)
        print(f"wrote {args.html}", file=sys.stderr)
    return 0 if result.solved else 1
