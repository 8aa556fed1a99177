"""Planning step: the default's factor on the thinnest feature, against planning time.

The default planning step is `PLANNING_STEP_FACTOR` x (thinnest obstacle + thinnest
link) (`MotionCheckSettings`). For each factor, the same MBM problems and seeds: planning
time (median, mean), solve time, segments that failed certification and were repaired.
Prints a table; `--json OUT` writes it.

    python scripts/bench_step.py --mbm ../shared/mbm/panda --factors 1 1.5 2 3 --per-scene 8
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import warnings

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from planner.io.mbm import MbmSuite  # noqa: E402
from planner.planning import plan  # noqa: E402
from planner.planning.settings import (  # noqa: E402
    PLANNING_STEP_FACTOR,
    MotionCheckSettings,
    PlanSettings,
)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mbm", default="../shared/mbm/panda", help="MBM folder (Panda or Fetch)")
    ap.add_argument("--factors", type=float, nargs="+", default=[1.0, 1.5, 2.0, 3.0])
    ap.add_argument("--per-scene", type=int, default=8, help="problems per scene family")
    ap.add_argument("--seeds", type=int, default=3, help="seeds per problem")
    ap.add_argument("--scenes", nargs="*", default=None, help="scene families (default: all)")
    ap.add_argument("--time-limit", type=float, default=10.0, help="[s] per problem")
    ap.add_argument(
        "--check-budget", type=int, default=None, help="checks per problem (default: none)"
    )
    ap.add_argument("--json", default=None, help="write the table here")
    args = ap.parse_args()
    warnings.simplefilter("ignore")  # MBM's values a few microradians past a limit

    suite = MbmSuite(args.mbm)
    rows = []
    for scene in args.scenes or suite.scene_names():
        problems = [suite.problem(scene, i) for i in suite.indices(scene)[: args.per_scene]]
        for factor in args.factors:
            times, solves, repaired, solved = [], [], 0, 0
            for k, problem in enumerate(problems):
                default = MotionCheckSettings().resolved_planning_step(problem)
                step = default * factor / PLANNING_STEP_FACTOR
                motion = MotionCheckSettings(planning_step=float(np.clip(step, 1e-3, None)))
                for seed in range(args.seeds):
                    settings = PlanSettings(
                        seed=100 * k + seed,
                        simplify=False,
                        time_limit=args.time_limit,
                        check_budget=args.check_budget,
                        motion=motion,
                    )
                    r = plan(problem, settings)
                    solved += r.solved
                    repaired += r.repaired_segments
                    times.append(r.planning_time)
                    solves.append(r.solve_time)
            rows.append(
                {
                    "scene": scene,
                    "factor": factor,
                    "runs": len(times),
                    "solved": solved,
                    "median_planning_time": float(np.median(times)),
                    "mean_planning_time": float(np.mean(times)),
                    "mean_solve_time": float(np.mean(solves)),
                    "repaired_segments": repaired,
                }
            )
            r = rows[-1]
            print(
                f"{scene:<24} x{factor:<4g} solved {solved}/{len(times)}  "
                f"median {r['median_planning_time'] * 1e3:7.1f} ms  "
                f"mean {r['mean_planning_time'] * 1e3:7.1f} ms  "
                f"solve {r['mean_solve_time'] * 1e3:7.1f} ms  repaired {repaired}",
                flush=True,
            )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
