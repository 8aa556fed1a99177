"""One bundled scene over many seeds: solve rate, verified paths, planning times.

For each seed the scene is planned with its own planner and time limit, once with the
sphere hierarchy in front of the exact check (the default) and, with `--exact`, once
with the exact coal check alone, alternating so that load hits both alike. Every
returned path is re-checked independently (python-fcl, exact meshes, 0.005 rad steps).
Prints a table; `--json OUT` writes the summary.

    python scripts/bench_scene.py scenes/baxter_shelf.yaml --seeds 20 --exact
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import asdict, dataclass, replace

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from planner.collision import make_checker  # noqa: E402
from planner.io.scene import load_scene, plan_settings  # noqa: E402
from planner.planning import plan  # noqa: E402
from planner.planning.verify import recheck_path  # noqa: E402


@dataclass
class Row:
    variant: str
    seed: int
    solved: bool
    valid: bool
    planning_time: float
    checks: int
    simplify_time: float
    path_length: float | None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene", help="a scene YAML file")
    ap.add_argument("--seeds", type=int, default=20, help="seeds 0 .. N-1")
    ap.add_argument("--time-limit", type=float, default=None, help="[s] (default: the scene's)")
    ap.add_argument("--exact", action="store_true", help="also plan with the exact check alone")
    ap.add_argument(
        "--exact-margin",
        type=float,
        default=None,
        help="[m] largest certificate margin asked of the exact meshes (default: the scene's)",
    )
    ap.add_argument("--recheck-step", type=float, default=0.005, help="[rad]")
    ap.add_argument("--json", default=None, help="write the summary here")
    args = ap.parse_args()

    spec = load_scene(args.scene)
    problem = spec.problem
    base = plan_settings(spec, time_limit=args.time_limit)
    if args.exact_margin is not None:
        base = replace(base, motion=replace(base.motion, exact_margin=args.exact_margin))
    variants = {"hierarchy": True} | ({"exact": False} if args.exact else {})
    recheck = make_checker(problem.robot, problem.world, "python-fcl")
    rows: list[Row] = []
    for seed in range(args.seeds):
        for name, hierarchy in variants.items():
            motion = replace(base.motion, hierarchy=hierarchy)
            settings = replace(base, seed=seed, motion=motion)
            res = plan(problem, settings)
            valid = (
                res.solved
                and recheck_path(
                    problem.robot, problem.world, res.path, step=args.recheck_step, checker=recheck
                ).valid
            )
            length = res.path_length if res.solved else None
            rows.append(
                Row(
                    name,
                    seed,
                    res.solved,
                    valid,
                    res.planning_time,
                    res.validity_checks,
                    res.simplify_time,
                    length,
                )
            )
            print(
                f"{name:<10} seed {seed:3d} solved={res.solved} valid={valid} "
                f"t={res.planning_time * 1e3:.1f} ms simp={res.simplify_time * 1e3:.1f} ms "
                f"checks={res.validity_checks}",
                flush=True,
            )
    summary = {
        "scene": spec.name,
        "dof": problem.robot.dof,
        "planner": base.planner,
        "time_limit": base.time_limit,
        "variants": {v: _stats([r for r in rows if r.variant == v]) for v in variants},
        "runs": [asdict(r) for r in rows],
    }
    print(f"\n{spec.name} ({problem.robot.dof} joints), {base.planner}, {base.time_limit:g} s")
    head = (
        f"{'variant':<12}{'seeds':>6}{'solved':>8}{'valid':>7}{'median ms':>11}{'p95 ms':>10}"
        f"{'simp ms':>9}{'returned ms':>13}{'length':>8}"
    )
    print(head)
    print("-" * len(head))
    for name, st in summary["variants"].items():
        print(
            f"{name:<12}{st['total']:>6}{st['solved']:>8}{st['valid']:>7}"
            f"{st['median_planning_time'] * 1e3:>11.1f}{st['p95_planning_time'] * 1e3:>10.1f}"
            f"{st['median_simplify_time'] * 1e3:>9.1f}{st['median_returned_time'] * 1e3:>13.1f}"
            f"{st['median_path_length']:>8.2f}"
        )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(summary, f, indent=2)
    return 0


def _stats(rows: list[Row]) -> dict:
    solved = [r for r in rows if r.solved]
    times = np.array([r.planning_time for r in solved] or [np.nan])
    simp = np.array([r.simplify_time for r in solved] or [np.nan])
    lengths = np.array([r.path_length for r in solved] or [np.nan], dtype=float)
    return {
        "total": len(rows),
        "solved": sum(r.solved for r in rows),
        "valid": sum(r.valid for r in rows),
        "median_planning_time": float(np.median(times)),
        "p95_planning_time": float(np.percentile(times, 95)),
        "median_validity_checks": float(np.median([r.checks for r in rows])),
        "median_simplify_time": float(np.median(simp)),
        # the time to the path a user receives: the median of planning + simplification
        "median_returned_time": float(np.median(times + simp)),
        "median_path_length": float(np.median(lengths)),
    }


if __name__ == "__main__":
    raise SystemExit(main())
