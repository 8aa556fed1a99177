"""Compare the certificate's exact-geometry fallback thresholds on MBM Panda problems.

`MotionCheckSettings.exact_margin` is the largest margin asked of the exact meshes
where the convex hulls miss it. Each problem is planned with every threshold in turn
(interleaved problem by problem, so machine load hits all variants alike), with its
joint goal and with its goal replaced by the flange pose (family sampling), and the
table gives solved count, median / mean / p95 planning time and median simplification
time per goal kind and threshold.

    python scripts/bench_certificate.py --per-scene 10 --json cert.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import replace

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from planner.io.mbm import MbmSuite  # noqa: E402
from planner.kinematics.kinematics import Kinematics
from planner.planning import plan  # noqa: E402
from planner.planning.goals import PoseGoal  # noqa: E402
from planner.planning.problem import Problem  # noqa: E402
from planner.planning.settings import PlanSettings

SCENES = ["table_pick_panda", "table_under_pick_panda", "box_panda", "bookshelf_small_panda"]
FRAME = "panda_link8"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mbm", default="../shared/mbm/panda", help="MBM Panda folder")
    ap.add_argument("--per-scene", type=int, default=10, help="problems per scene family")
    ap.add_argument("--scenes", nargs="*", default=SCENES, help="scene families")
    ap.add_argument(
        "--thresholds",
        nargs="*",
        type=float,
        default=[0.0, 0.005, 0.01, 0.02, float("inf")],
        help="exact_margin values [m] (0: hulls only; inf: every margin)",
    )
    ap.add_argument("--json", default=None, metavar="OUT", help="write the summary here")
    args = ap.parse_args()

    suite = MbmSuite(args.mbm)
    settings = PlanSettings(time_limit=10.0, seed=0)
    rows: dict[tuple[str, float], list[tuple[float, float, bool]]] = {
        (k, v): [] for k in ("joint", "pose") for v in args.thresholds
    }
    for family in args.scenes:
        for i in suite.indices(family)[: args.per_scene]:
            p = suite.problem(family, i)
            goal = PoseGoal(FRAME, Kinematics(p.robot).frame_pose(p.goal.q, FRAME), 1e-3, 1e-2)
            pose = Problem(p.robot, p.world, p.start, goal)
            for kind, problem in (("joint", p), ("pose", pose)):
                for v in args.thresholds:
                    motion = replace(settings.motion, exact_margin=v)
                    r = plan(problem, replace(settings, motion=motion))
                    rows[(kind, v)].append((r.planning_time, r.simplify_time, r.solved))

    summary = []
    print(
        f"{'goal':6s}{'exact <=':>9s}{'solved':>9s}{'median ms':>11s}{'mean ms':>9s}"
        f"{'p95 ms':>9s}{'simp ms':>9s}"
    )
    for (kind, v), runs in rows.items():
        a = np.array(runs, dtype=float)
        rec = {
            "goal": kind,
            "exact_margin": v if np.isfinite(v) else None,  # None: every margin
            "total": len(a),
            "solved": int(a[:, 2].sum()),
            "median_time": float(np.median(a[:, 0])),
            "mean_time": float(a[:, 0].mean()),
            "p95_time": float(np.percentile(a[:, 0], 95)),
            "median_simplify_time": float(np.median(a[:, 1])),
        }
        summary.append(rec)
        print(
            f"{kind:6s}{v:>9.3f}{rec['solved']:>5d}/{rec['total']:<3d}"
            f"{1e3 * rec['median_time']:>11.1f}{1e3 * rec['mean_time']:>9.1f}"
            f"{1e3 * rec['p95_time']:>9.1f}{1e3 * rec['median_simplify_time']:>9.1f}"
        )
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(summary, f, indent=1)
            f.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
