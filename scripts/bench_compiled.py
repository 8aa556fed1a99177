"""The compiled RRT-Connect against OMPL's, and margin queries of the open pairs only.

1. Exploration and speed: on MBM problems, over many seeds, the same checker and
   planning step for both planners: median collision checks per solve (the two should
   explore alike: same algorithm, other random numbers), median solve time and
   microseconds per check.
2. Margin queries (what the certificate asks the exact level for): on random states, the
   pairs whose sphere bound is below 2 cm asked for a 2 cm margin, by coal's broad phase
   over every pair and by one narrow phase per open pair; time per query and agreement.

Prints tables; `--json OUT` writes them.

    python scripts/bench_compiled.py --problems table_pick_panda:1 box_panda:2 --seeds 100
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from planner.collision import make_checker  # noqa: E402
from planner.io.mbm import MbmSuite  # noqa: E402
from planner.model.reach import expected_point_motion, point_speed_bounds  # noqa: E402
from planner.planning import rrt_connect  # noqa: E402
from planner.planning.motion import SegmentValidator  # noqa: E402
from planner.planning.ompl import JointSpace, JointSpaceSetup, seed_ompl  # noqa: E402
from planner.planning.planners import POINT_MOTION_RANGE, RRTConnectSettings  # noqa: E402
from planner.planning.settings import MotionCheckSettings  # noqa: E402


def explore(problem, seeds: int, limit: float) -> dict:
    """Checks and solve times of both planners over `seeds` seeds on one problem."""
    robot = problem.robot
    checker = make_checker(robot, problem.world, hierarchy=True)
    step = MotionCheckSettings().resolved_planning_step(problem)
    reach = POINT_MOTION_RANGE / expected_point_motion(robot)
    r = point_speed_bounds(robot)
    rrt_connect.warm_up(checker)
    out = {"compiled": {"checks": [], "time": []}, "ompl": {"checks": [], "time": []}}
    for seed in range(seeds):
        checker.checks = 0
        t = time.perf_counter()
        sol = rrt_connect.solve(
            checker,
            problem.start,
            problem.goal.q,
            speed_bounds=r,
            step=step,
            reach=reach,
            seed=seed,
            deadline=time.perf_counter() + limit,
        )
        if sol.path is not None:
            out["compiled"]["time"].append(time.perf_counter() - t)
            out["compiled"]["checks"].append(checker.checks)
        checker.checks = 0
        seed_ompl(seed)
        segments = SegmentValidator(
            robot, checker.is_valid, step, speed_bounds=r, states_valid=checker.motion_states_valid
        )
        setup = JointSpaceSetup(JointSpace(robot), checker.is_valid, segments)
        try:
            setup.set_start(problem.start)
            setup.set_goal_configuration(problem.goal.q)
            setup.set_planner("RRTConnect", RRTConnectSettings(range=reach))
            setup.setup()
            t = time.perf_counter()
            found = setup.solve(limit)
            dt = time.perf_counter() - t
        finally:
            setup.close()
        if found:
            out["ompl"]["time"].append(dt)
            out["ompl"]["checks"].append(checker.checks)
    summary = {}
    for name, d in out.items():
        checks, times = np.array(d["checks"]), np.array(d["time"])
        summary[name] = {
            "solved": len(checks),
            "median_checks": float(np.median(checks)) if len(checks) else float("nan"),
            "median_solve_ms": float(np.median(times) * 1e3) if len(times) else float("nan"),
            "us_per_check": float(times.sum() / max(checks.sum(), 1) * 1e6),
        }
    return summary


def margin_queries(problem, n: int, margin: float = 0.02) -> dict:
    """Broad-phase margin query over all pairs vs hull distances of the open pairs only.

    On random states, the pairs whose sphere bound is short of `margin` are asked their
    hull distances (what certificates ask). Distances are lower bounds (less coal's GJK
    tolerance): where they prove the margin, the broad phase must grant it too
    (`consistent` counts those states and the ones where the distances do not prove it).
    """
    robot = problem.robot
    h = make_checker(robot, problem.world, hierarchy=True)
    exact = h.exact
    rng = np.random.default_rng(0)
    agree, t_broad, t_pairs, open_pairs = 0, 0.0, 0.0, 0
    for _ in range(n):
        q = robot.space.random_configuration(rng)
        m = np.zeros(len(h.pairs))
        short = np.flatnonzero(h.clearance_bounds(q) < margin)
        m[short] = margin
        open_pairs += len(short)
        t = time.perf_counter()
        full = exact.is_valid_with_margins(q, m)
        t_broad += time.perf_counter() - t
        t = time.perf_counter()
        each = bool(np.all(exact.pairs_distance_bounds(q, short) >= margin)) if len(short) else True
        t_pairs += time.perf_counter() - t
        agree += full or not each
    return {
        "states": n,
        "consistent": agree,
        "broad_phase_us": t_broad / n * 1e6,
        "open_pairs_us": t_pairs / n * 1e6,
        "mean_open_pairs": open_pairs / n,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mbm", default="../shared/mbm/panda", help="MBM folder")
    ap.add_argument("--problems", nargs="+", default=["table_pick_panda:1", "box_panda:2"])
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--time-limit", type=float, default=10.0, help="[s] per solve")
    ap.add_argument("--states", type=int, default=3000, help="random states for part 2")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    suite = MbmSuite(args.mbm)
    report: dict = {"explore": {}, "margins": {}}
    print(
        f"{'problem':<28}{'planner':<10}{'solved':>7}{'checks':>9}{'solve ms':>10}{'us/check':>10}"
    )
    for spec in args.problems:
        scene, index = spec.rsplit(":", 1)
        problem = suite.problem(scene, int(index))
        s = explore(problem, args.seeds, args.time_limit)
        report["explore"][spec] = s
        for name, v in s.items():
            print(
                f"{spec:<28}{name:<10}{v['solved']:>7}{v['median_checks']:>9.0f}"
                f"{v['median_solve_ms']:>10.1f}{v['us_per_check']:>10.2f}"
            )
        report["margins"][spec] = m = margin_queries(problem, args.states)
        print(
            f"{spec:<28}margins: {m['consistent']}/{m['states']} consistent, broad phase "
            f"{m['broad_phase_us']:.1f} us, open pairs only {m['open_pairs_us']:.1f} us "
            f"({m['mean_open_pairs']:.1f} open pairs)"
        )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
