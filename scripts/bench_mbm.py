"""Benchmark on the MotionBenchMaker Panda problems: solve rate, verified paths, planning times.

Every returned path is re-checked independently (python-fcl, exact meshes, 0.005 rad
steps). Prints a per-scene table (`returned ms`: the median over problems of planning +
simplification, the time to the path a user receives); `--json OUT` writes the summary
and every problem's outcome.

    python scripts/bench_mbm.py --mbm ../shared/mbm/panda --per-scene 100 --planner RRTConnect
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass, replace

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from planner.collision import CertificateRule, make_checker  # noqa: E402
from planner.io.mbm import MbmSuite  # noqa: E402
from planner.planning import plan  # noqa: E402
from planner.planning.joint_runners import rrt_connect_defaults  # noqa: E402
from planner.planning.planners import RRTConnectSettings, planner_spec  # noqa: E402
from planner.planning.settings import Exploration, MotionCheckSettings, PlanSettings  # noqa: E402
from planner.planning.verify import certify_path, recheck_path  # noqa: E402


@dataclass
class Row:
    scene: str
    index: int
    solved: bool
    valid: bool
    planning_time: float
    simplify_time: float
    solve_time: float  # OMPL's solve alone: planning time less certification and repair
    path_length: float
    checks: int
    repaired: int
    error: str = ""
    certified: bool | None = None  # `planner verify`'s certificate of the path (--certify)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mbm", default="../shared/mbm/panda", help="MBM Panda folder")
    ap.add_argument(
        "--per-scene", type=int, default=100, help="problems per scene family (max 100)"
    )
    ap.add_argument("--planner", default="RRTConnect")
    ap.add_argument(
        "--range", type=float, default=None, help="[rad] RRT-Connect's range (default: from reach)"
    )
    ap.add_argument("--time-limit", type=float, default=10.0, help="[s] per problem")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--vary-seed",
        action="store_true",
        help="seed + problem index for each problem (one seed for all correlates the luck "
        "of a family's similar problems)",
    )
    ap.add_argument("--scenes", nargs="*", default=None, help="scene families (default: all 7)")
    ap.add_argument(
        "--recheck-step", type=float, default=0.005, help="[rad] independent re-check step"
    )
    ap.add_argument(
        "--planning-step", type=float, default=None, help="[m] (default: from geometry)"
    )
    ap.add_argument("--verify-step", type=float, default=0.002, help="[m]")
    ap.add_argument(
        "--exact-margin",
        type=float,
        default=MotionCheckSettings.exact_margin,
        help="[m] largest certificate margin asked of the exact meshes (0: none)",
    )
    ap.add_argument("--no-simplify", action="store_true")
    ap.add_argument("--planning-margins", action="store_true", help="margin queries while planning")
    ap.add_argument(
        "--no-hierarchy", action="store_true", help="the exact coal check alone (no sphere level)"
    )
    ap.add_argument("--ompl", action="store_true", help="OMPL's RRT-Connect, not the compiled one")
    ap.add_argument(
        "--tree-ratio",
        type=float,
        default=Exploration.tree_ratio,
        help="the compiled RRT-Connect's tree balance (0: alternate, as OMPL's)",
    )
    ap.add_argument("--direct", action="store_true", help="try the straight motion first")
    ap.add_argument(
        "--grow-connect", action="store_true", help="VAMP's connect step (compiled RRT-Connect)"
    )

    ap.add_argument(
        "--discrete-verify", action="store_true", help="verify at --verify-step, no certificate"
    )
    ap.add_argument(
        "--certify",
        action="store_true",
        help="also certify every returned path as `planner verify` does (a fresh checker)",
    )
    ap.add_argument("--json", default=None, help="write the summary here")
    ap.add_argument("--quiet", action="store_true", help="no per-problem lines")
    args = ap.parse_args()

    suite = MbmSuite(args.mbm)
    planner_settings = None
    if planner_spec(args.planner).settings_type is RRTConnectSettings:
        rrt = rrt_connect_defaults(suite.robot)
        planner_settings = replace(
            rrt,
            range=rrt.range if args.range is None else args.range,
            compiled=not args.ompl,
            exploration=Exploration(args.tree_ratio, args.direct, args.grow_connect),
        )
    settings = PlanSettings(
        planner=args.planner,
        time_limit=args.time_limit,
        seed=args.seed,
        simplify=not args.no_simplify,
        planner_settings=planner_settings,
        motion=MotionCheckSettings(
            hierarchy=not args.no_hierarchy,
            planning_step=args.planning_step,
            verify_step=args.verify_step,
            planning_margins=args.planning_margins,
            certify=not args.discrete_verify,
            exact_margin=args.exact_margin,
        ),
    )
    rows: list[Row] = []
    t_all = time.perf_counter()
    for scene in args.scenes or suite.scene_names():
        for index in suite.indices(scene)[: args.per_scene]:
            problem = suite.problem(scene, index)
            if args.vary_seed:
                settings = replace(settings, seed=args.seed + index)
            try:
                res = plan(problem, settings)
            except Exception as e:  # recorded, the benchmark goes on
                nan = np.nan
                rows.append(Row(scene, index, False, False, nan, nan, nan, nan, 0, 0, repr(e)))
                print(f"{scene} {index:04d} ERROR {e}", flush=True)
                continue
            valid, certified = False, None
            if res.solved:
                chk = make_checker(problem.robot, problem.world, "python-fcl")
                valid = recheck_path(
                    problem.robot, problem.world, res.path, step=args.recheck_step, checker=chk
                ).valid
                if args.certify:
                    certified = _certified(problem, res.path, settings.motion)
            rows.append(
                Row(
                    scene,
                    index,
                    res.solved,
                    valid,
                    res.planning_time,
                    res.simplify_time,
                    res.solve_time,
                    res.path_length,
                    res.validity_checks,
                    res.repaired_segments,
                    certified=certified,
                )
            )
            if not args.quiet:
                print(
                    f"{scene} {index:04d} solved={res.solved} valid={valid} "
                    f"t={res.planning_time * 1e3:.1f}ms simp={res.simplify_time * 1e3:.1f}ms "
                    f"checks={res.validity_checks} repaired={res.repaired_segments}",
                    flush=True,
                )
    wall = time.perf_counter() - t_all
    summary = summarise(rows, args, wall)
    print_table(summary)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(summary, f, indent=2)
    return 0


def _certified(problem, path, motion: MotionCheckSettings) -> bool:
    """`planner verify`'s verdict on `path`: a fresh checker, the planning certificate."""
    checker = make_checker(problem.robot, problem.world, hierarchy=True)
    rule = CertificateRule(motion.certify_tolerance, exact_margin=motion.exact_margin)
    return certify_path(problem.robot, path, checker, rule).certified


def _stats(rows: list[Row]) -> dict:
    solved = [r for r in rows if r.solved]
    times = np.array([r.planning_time for r in solved]) if solved else np.array([np.nan])
    simp = np.array([r.simplify_time for r in solved]) if solved else np.array([np.nan])
    lengths = np.array([r.path_length for r in solved]) if solved else np.array([np.nan])
    return {
        "total": len(rows),
        "solved": len(solved),
        "valid": sum(r.valid for r in rows),
        "certified": sum(bool(r.certified) for r in rows),
        "errors": sum(bool(r.error) for r in rows),
        "median_planning_time": float(np.median(times)),
        "p95_planning_time": float(np.percentile(times, 95)),
        "median_simplify_time": float(np.median(simp)),
        # what the user waits for: the median over problems of planning + simplification
        "median_returned_time": float(np.median(times + simp)),
        "median_solve_time": float(np.median([r.solve_time for r in solved])) if solved else 0.0,
        "median_path_length": float(np.median(lengths)),
        "median_validity_checks": float(np.median([r.checks for r in solved])) if solved else 0.0,
        "repaired_paths": sum(r.repaired > 0 for r in rows),
    }


def summarise(rows: list[Row], args, wall: float) -> dict:
    out = _stats(rows)
    out["per_scene"] = {
        s: _stats([r for r in rows if r.scene == s]) for s in dict.fromkeys(r.scene for r in rows)
    }
    out["planner"] = args.planner
    out["compiled"] = not args.ompl
    out["exploration"] = {
        "tree_ratio": args.tree_ratio,
        "direct": args.direct,
        "grow_connect": args.grow_connect,
    }
    out["time_limit"] = args.time_limit
    out["recheck_step"] = args.recheck_step
    out["wall_time"] = wall
    out["failures"] = [
        {
            "scene": r.scene,
            "index": r.index,
            "solved": r.solved,
            "valid": r.valid,
            "certified": r.certified,
            "error": r.error,
        }
        for r in rows
        if not (r.solved and r.valid) or r.certified is False
    ]
    # every problem's outcome, so that runs split by scene can be merged exactly
    out["runs"] = [
        {
            "scene": r.scene,
            "index": r.index,
            "solved": r.solved,
            "valid": r.valid,
            "certified": r.certified,
            "planning_time": None if np.isnan(r.planning_time) else r.planning_time,
            "solve_time": None if np.isnan(r.solve_time) else r.solve_time,
            "simplify_time": None if np.isnan(r.simplify_time) else r.simplify_time,
            "path_length": None if np.isnan(r.path_length) else r.path_length,
            "checks": r.checks,
        }
        for r in rows
    ]
    return out


def print_table(s: dict) -> None:
    head = (
        f"{'scene':<24}{'total':>6}{'solved':>8}{'valid':>7}{'cert':>6}{'median ms':>11}"
        f"{'p95 ms':>10}{'simp ms':>9}{'returned ms':>13}{'length':>8}"
    )
    print(head)
    print("-" * len(head))
    for name, st in list(s["per_scene"].items()) + [("ALL", s)]:
        print(
            f"{name:<24}{st['total']:>6}{st['solved']:>8}{st['valid']:>7}{st['certified']:>6}"
            f"{st['median_planning_time'] * 1e3:>11.1f}{st['p95_planning_time'] * 1e3:>10.1f}"
            f"{st['median_simplify_time'] * 1e3:>9.1f}{st['median_returned_time'] * 1e3:>13.1f}"
            f"{st['median_path_length']:>8.2f}"
        )


if __name__ == "__main__":
    raise SystemExit(main())
