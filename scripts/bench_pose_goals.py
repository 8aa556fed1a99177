"""Pose goals on the MBM Panda problems: three goal strategies side by side, IK time included.

Each problem's joint goal is replaced by its flange pose (FK of the goal, tolerance
1 mm / 0.01 rad). Strategies, in one run:

- single: one IK solution from the default seed (mid-range), planned to as a joint goal;
- restarts: IK with random restarts until the first collision-free solution;
- families: IK solutions sampled across families, handed to the planner as several
  goals, more sampled while it runs (`plan()` with a `PoseGoal`);
- families-python-ik: the same with the IK loop in Python (`IkSettings(compiled=False)`),
  the sampler's IK before it was compiled (not run unless asked for);
- families-ompl: the Python IK loop and OMPL's RRT-Connect with a sampled goal region
  (`RRTConnectSettings(compiled=False)`), how pose goals were planned before the compiled
  planner took several goal roots (its segment repairs are OMPL's too; not run unless
  asked for).

Times are planning times with IK included (simplification excluded), with the
original joint goal ("joint") as the reference. Every solved path is checked: its end
pose within tolerance, and the independent python-fcl re-check at 0.005 rad.

    python scripts/bench_pose_goals.py --mbm ../shared/mbm/panda --per-scene 100 --json pose.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from planner.collision import make_checker  # noqa: E402
from planner.errors import InputError  # noqa: E402
from planner.io.mbm import MbmSuite  # noqa: E402
from planner.kinematics.ik import IkSettings, IkSolver  # noqa: E402
from planner.kinematics.kinematics import Kinematics
from planner.planning import plan  # noqa: E402
from planner.planning.goals import PoseGoal  # noqa: E402
from planner.planning.planners import RRTConnectSettings  # noqa: E402
from planner.planning.problem import Problem  # noqa: E402
from planner.planning.settings import MotionCheckSettings, PlanSettings  # noqa: E402
from planner.planning.verify import recheck_path  # noqa: E402

STRATEGIES = ("joint", "single", "restarts", "families", "families-python-ik", "families-ompl")
DEFAULT_STRATEGIES = STRATEGIES[:4]


def ik_then_plan(problem, goal: PoseGoal, settings: PlanSettings, *, restarts: bool):
    """IK first (one seed, or restarts until a collision-free solution), then a joint-goal plan."""
    robot = problem.robot
    checker = make_checker(robot, problem.world)  # set-up, not timed (as inside plan())
    rng = np.random.default_rng(settings.seed)
    solver = IkSolver(
        robot, goal.frame, IkSettings(time_budget=5e-3, restarts=restarts, seed=settings.seed)
    )
    t0 = time.perf_counter()
    q = None
    seed = robot.space.neutral()
    while True:  # one IK call (5 ms budget) for "single"; calls until valid for "restarts"
        res = solver.solve(goal.pose, seed, rng=rng)
        if res.solved and robot.space.within_limits(res.q) and checker.is_valid(res.q):
            q = res.q
            break
        if not restarts or time.perf_counter() - t0 >= settings.time_limit:
            break
        seed = robot.space.random_configuration(rng)
    ik_time = time.perf_counter() - t0
    if q is None:
        return None, ik_time
    remaining = settings.time_limit - ik_time
    if remaining <= 0:
        return None, ik_time
    joint = Problem(robot, problem.world, problem.start, q, name=problem.name)
    r = plan(joint, replace(settings, time_limit=remaining), checker=checker)
    return r, ik_time + r.planning_time


def run_strategy(strategy: str, problem, goal: PoseGoal, settings, variants: dict):
    """One strategy on one problem: (result or None, planning time with IK [s])."""
    robot = problem.robot
    if strategy == "joint":  # the reference: the original joint goal
        r = plan(problem, settings)
        return r, r.planning_time
    if strategy.startswith("families"):  # planning_time includes the goal sampling
        r = plan(
            Problem(robot, problem.world, problem.start, goal), variants.get(strategy, settings)
        )
        return r, r.planning_time
    return ik_then_plan(problem, goal, settings, restarts=strategy == "restarts")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mbm", default="../shared/mbm/panda", help="MBM folder (Panda or Fetch)")
    ap.add_argument(
        "--per-scene", type=int, default=100, help="problems per scene family (max 100)"
    )
    ap.add_argument("--planner", default="RRTConnect")
    ap.add_argument("--time-limit", type=float, default=10.0, help="[s] per problem, IK included")
    ap.add_argument(
        "--frame",
        default=None,
        help="the frame of the pose goals (default: panda_link8, Fetch's gripper_link)",
    )
    ap.add_argument("--strategies", nargs="*", default=list(DEFAULT_STRATEGIES), choices=STRATEGIES)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--exact-margin",
        type=float,
        default=MotionCheckSettings.exact_margin,
        help="[m] largest certificate margin asked of the exact meshes (0: none)",
    )
    ap.add_argument("--json", default=None, help="write the summary here")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args()

    suite = MbmSuite(args.mbm)
    if args.frame is None:
        args.frame = (
            "gripper_link"
            if "fetch" in os.path.basename(os.path.abspath(args.mbm))
            else "panda_link8"
        )
    settings = PlanSettings(
        planner=args.planner,
        time_limit=args.time_limit,
        seed=args.seed,
        motion=MotionCheckSettings(exact_margin=args.exact_margin),
    )
    sampling = settings.goal_sampling
    python_ik = replace(
        settings, goal_sampling=replace(sampling, ik=replace(sampling.ik, compiled=False))
    )
    variants = {
        "families-python-ik": python_ik,
        "families-ompl": replace(python_ik, planner_settings=RRTConnectSettings(compiled=False)),
    }
    rows: dict[str, list[dict]] = {s: [] for s in args.strategies}
    wall = time.perf_counter()
    for family in suite.scene_names():
        for index in suite.indices(family)[: args.per_scene]:
            problem = suite.problem(family, index)
            robot = problem.robot
            goal = PoseGoal(
                args.frame, Kinematics(robot).frame_pose(problem.goal.q, args.frame), 1e-3, 1e-2
            )
            for strategy in args.strategies:
                try:
                    r, t = run_strategy(strategy, problem, goal, settings, variants)
                    invalid = None
                except InputError as e:  # the start (or a joint goal) is invalid input
                    r, t, invalid = None, float("nan"), str(e)
                solved = r is not None and r.solved
                valid = False
                if solved:
                    end = Kinematics(robot).frame_pose(r.path[-1], args.frame)
                    valid = (
                        goal.satisfied_by(end)
                        and recheck_path(robot, problem.world, r.path, step=0.005).valid
                    )
                row = {"scene": family, "index": index, "solved": solved, "valid": valid, "time": t}
                if invalid is not None:
                    row["invalid_input"] = invalid
                if strategy.startswith("families") and r is not None:
                    row["families"] = len(r.goal.goals_per_family) if r.goal is not None else 0
                rows[strategy].append(row)
                if not args.quiet:
                    print(
                        f"{family} {index:04d} {strategy:18s} solved={solved} valid={valid} "
                        f"t={t * 1e3:.1f}ms" + (f" invalid input: {invalid}" if invalid else ""),
                        flush=True,
                    )
    summary = {s: _stats(v) for s, v in rows.items()}
    if "joint" in rows:  # per problem: strategy time / joint-goal time, where both are valid
        for s in args.strategies:
            ratios = [
                r["time"] / j["time"]
                for r, j in zip(rows[s], rows["joint"], strict=True)
                if r["valid"] and j["valid"]
            ]
            summary[s]["paired"] = len(ratios)
            summary[s]["median_ratio_to_joint"] = float(np.median(ratios)) if ratios else None
    summary["wall_time"] = time.perf_counter() - wall
    summary["time_limit"] = args.time_limit
    print(
        f"{'strategy':<19}{'total':>7}{'invalid':>8}{'solved':>8}{'valid':>7}{'median ms':>11}"
        f"{'p95 ms':>10}{'x joint (median, paired)':>26}"
    )
    for s in args.strategies:
        st = summary[s]
        ratio = st.get("median_ratio_to_joint")
        paired = "" if ratio is None else f"{ratio:.2f} ({st['paired']})"
        print(
            f"{s:<19}{st['total']:>7}{st['invalid_input']:>8}{st['solved']:>8}{st['valid']:>7}"
            f"{st['median_time'] * 1e3:>11.1f}{st['p95_time'] * 1e3:>10.1f}{paired:>26}"
        )
    if args.json:
        with open(args.json, "w") as f:
            json.dump({**summary, "rows": rows}, f, indent=2)
    return 0


def _stats(rows: list[dict]) -> dict:
    times = np.array([r["time"] for r in rows if r["solved"]] or [np.nan])
    return {
        "total": len(rows),
        "invalid_input": sum("invalid_input" in r for r in rows),
        "solved": sum(r["solved"] for r in rows),
        "valid": sum(r["valid"] for r in rows),
        "median_time": float(np.median(times)),
        "p95_time": float(np.percentile(times, 95)),
    }


if __name__ == "__main__":
    raise SystemExit(main())
