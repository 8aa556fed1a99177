"""Compiled simplification settings side by side: each MBM problem planned once, then
simplified with every variant on the same raw path.

Each problem is planned unsimplified (`plan()`, the bench_mbm settings, seed = problem
index; or a bundled scene per seed with `--scene`), then `shortcut.simplify` runs once
per variant on the planner's verified path, with the checker and the certificate rule
`plan()` would use (untimed calls first load the compiled code and warm the problem's
data). Variants are `ShortcutSettings` overrides given as JSON. The table gives per
variant the median simplification time, the median over problems of (planning +
simplification) over the median planning time, the median path length (exact: the same
seed gives the same path) and what the candidates spent. Every returned segment is
certified by construction; `--recheck` re-checks each variant's paths with python-fcl
at 0.005 rad as well.

    python scripts/bench_simplify.py --mbm ../shared/mbm/panda --per-scene 100 \\
        --variants '{}' '{"patience": 20, "patience_per_vertex": 0, "min_gain": 0.003}'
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
from planner.io.mbm import MbmSuite  # noqa: E402
from planner.io.scene import load_scene, plan_settings  # noqa: E402
from planner.planning import plan  # noqa: E402
from planner.planning import shortcut as compiled_shortcut  # noqa: E402
from planner.planning.joint_runners import MotionChecks  # noqa: E402
from planner.planning.motion import path_length  # noqa: E402
from planner.planning.planners import planner_spec  # noqa: E402
from planner.planning.session import PlanningSession  # noqa: E402
from planner.planning.settings import PlanSettings  # noqa: E402
from planner.planning.simplify import CompiledChecks  # noqa: E402
from planner.planning.verify import recheck_path  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mbm", default="../shared/mbm/panda", help="MBM folder (Panda or Fetch)")
    ap.add_argument("--per-scene", type=int, default=100, help="problems per family")
    ap.add_argument(
        "--scene", default=None, help="a bundled scene YAML instead of MBM, planned per seed"
    )
    ap.add_argument("--seeds", type=int, default=20, help="with --scene: seeds 0 .. N-1")
    ap.add_argument("--scenes", nargs="*", default=None, help="families (default: all)")
    ap.add_argument(
        "--variants",
        nargs="*",
        default=["{}"],
        help="ShortcutSettings overrides, one JSON object per variant ('{}': the defaults)",
    )
    ap.add_argument("--recheck", action="store_true", help="python-fcl re-check of every path")
    ap.add_argument("--json", default=None, help="write the summary and every run here")
    args = ap.parse_args()
    variants = [json.loads(v) for v in args.variants]
    settings_of = [compiled_shortcut.ShortcutSettings(**v) for v in variants]

    runs = []
    for scene, index, problem, settings in _problems(args):
        try:
            res = plan(problem, settings)
        except Exception as e:  # an invalid input is recorded, the benchmark goes on
            print(f"{scene} {index:04d} ERROR {e}", flush=True)
            continue
        if not res.solved:
            continue
        checker = PlanningSession.of(problem, settings).checker()
        spec = planner_spec(settings.planner)
        planner_settings = spec.settings_for(problem.robot, settings.planner_settings)
        cc = CompiledChecks.of(MotionChecks(problem, settings, checker, planner_settings))
        if cc is None:
            print(f"{scene} {index:04d}: no compiled simplification here", flush=True)
            continue
        cc.warm_up()
        # one untimed run on this path first: the first call on a problem pays its misses
        cc.simplify(res.path, settings.seed + 1, settings_of[0])
        run = dict(scene=scene, index=index, plan=res.planning_time, variants=[])
        fcl = make_checker(problem.robot, problem.world, "python-fcl") if args.recheck else None
        for st in settings_of:
            t = time.perf_counter()
            out, rep = cc.simplify(res.path, settings.seed, st)
            dt = time.perf_counter() - t
            valid = None
            if fcl is not None:
                valid = recheck_path(
                    problem.robot, problem.world, out, step=0.005, checker=fcl
                ).valid
            run["variants"].append(
                dict(
                    time=dt,
                    length=path_length(problem.robot, out),
                    vertices=len(out),
                    candidates=rep.coarse,
                    certificates=rep.certificates,
                    given_up=rep.given_up,
                    valid=valid,
                )
            )
        runs.append(run)
    summary = _summary(runs, variants)
    _print(summary)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"variants": summary, "runs": runs}, f, indent=1)
    return 0


def _problems(args):
    """(family, index, problem, unsimplified settings) of each run: MBM or a scene's seeds."""
    if args.scene:
        spec = load_scene(args.scene)
        base = plan_settings(spec)
        for seed in range(args.seeds):
            yield spec.name, seed, spec.problem, replace(base, seed=seed, simplify=False)
        return
    suite = MbmSuite(args.mbm)
    for scene in args.scenes or suite.scene_names():
        for index in suite.indices(scene)[: args.per_scene]:
            yield (
                scene,
                index,
                suite.problem(scene, index),
                PlanSettings(seed=index, simplify=False),
            )


def _summary(runs: list[dict], variants: list[dict]) -> list[dict]:
    plan_med = float(np.median([r["plan"] for r in runs])) if runs else float("nan")
    out = []
    for i, v in enumerate(variants):
        rows = [r["variants"][i] for r in runs]
        returned = [r["plan"] + r["variants"][i]["time"] for r in runs]
        out.append(
            dict(
                settings=v,
                problems=len(rows),
                median_planning_time=plan_med,
                median_simplify_time=float(np.median([x["time"] for x in rows])),
                returned_over_planning=float(np.median(returned)) / plan_med,
                median_path_length=float(np.median([x["length"] for x in rows])),
                mean_candidates=float(np.mean([x["candidates"] for x in rows])),
                mean_certificates=float(np.mean([x["certificates"] for x in rows])),
                mean_given_up=float(np.mean([x["given_up"] for x in rows])),
                valid=_valid_count(rows),
            )
        )
    return out


def _valid_count(rows: list[dict]) -> int | None:
    """Paths the re-check passed, or None without `--recheck`."""
    if not rows or rows[0]["valid"] is None:
        return None
    return sum(bool(x["valid"]) for x in rows)


def _print(summary: list[dict]) -> None:
    if not summary:
        print("no problem solved")
        return
    print(
        f"{summary[0]['problems']} problems, median planning "
        f"{summary[0]['median_planning_time'] * 1e3:.2f} ms"
    )
    head = ("variant", "simp ms", "ret/plan", "length", "cand", "cert", "given up")
    print(f"{head[0]:60s} " + " ".join(f"{h:>8s}" for h in head[1:]))
    for s in summary:
        print(
            f"{json.dumps(s['settings']):60s} {s['median_simplify_time'] * 1e3:8.2f} "
            f"{s['returned_over_planning']:8.2f} {s['median_path_length']:7.3f} "
            f"{s['mean_candidates']:5.0f} {s['mean_certificates']:5.1f} {s['mean_given_up']:8.1f}"
            + ("" if s["valid"] is None else f"  valid {s['valid']}/{s['problems']}")
        )


if __name__ == "__main__":
    sys.exit(main())
