"""Benchmark constrained planning: every scene x space x projection x variant over N seeds.

Scenes: the bundled constrained scenes (scenes/panda_glass_upright.yaml,
panda_table_slide.yaml, panda_wipe_upright.yaml) and, when ../shared/mbm/panda is
there, the MotionBenchMaker shelf (bookshelf_small), bookshelf_tall, bookshelf_thin,
cage, table_pick, table_under_pick and box problems with the hand's axis kept within 2
degrees of straight down (start and goal re-solved upright by IK at the request's hand
positions, raised by up to 15 cm where the upright hand does not fit there; problems
where that fails are skipped). Run k of an MBM
family plans its k-th upright problem with seed k; run k of a bundled scene plans it
with seed k.

Per run: solved, wall time of `plan()` (planning + simplification; a failure counts as
the time limit), the maximum constraint residual along the path interpolated at
0.005 rad, the minimum hull distance of the moving links to the obstacles along the path
(at 0.01 rad steps, leaving out 0.1 rad around the start and the goal, which no
projection may move; hulls contain the meshes, so this is a lower bound), and the
independent python-fcl re-check at 0.005 rad, and the path length [rad] (median over
solved runs) and its ratio to the same problem planned without the constraint. Variants:
`--deltas` (OMPL's geodesic step) and `--shortcuts` (`none`: no shortcuts on the
manifold, so `none` against `default` is the length before and after them). Prints one
table row per scene x space x projection x variant; `--json OUT` writes those records
(`success_rate`, `median_time`, `p95_time`, `max_residual`, `min_clearance`, ...) and the
runs.

    flock /work/.bench.lock python scripts/bench_constrained.py --seeds 20 --json out.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import asdict, dataclass, replace
from itertools import product

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from planner.collision import make_checker  # noqa: E402
from planner.constraints import AxisConstraint  # noqa: E402
from planner.errors import PlannerError  # noqa: E402
from planner.io.scene import load_scene, plan_settings  # noqa: E402
from planner.kinematics.clearance import MovingClearanceQuery  # noqa: E402
from planner.kinematics.ik import IkSettings, IkSolver  # noqa: E402
from planner.kinematics.kinematics import Kinematics
from planner.planning import plan  # noqa: E402
from planner.planning.motion import interpolate_path  # noqa: E402
from planner.planning.problem import Problem  # noqa: E402
from planner.planning.settings import ConstrainedSettings, PlanSettings, Projection, Space  # noqa: E402
from planner.planning.verify import recheck_path  # noqa: E402

ROOT = os.path.join(os.path.dirname(__file__), "..")
SCENES = ["panda_glass_upright", "panda_table_slide", "panda_wipe_upright"]
MBM_FAMILIES = {
    "mbm_shelf_upright": "bookshelf_small_panda",
    "mbm_bookshelf_tall_upright": "bookshelf_tall_panda",
    "mbm_bookshelf_thin_upright": "bookshelf_thin_panda",
    "mbm_cage_upright": "cage_panda",
    "mbm_table_pick_upright": "table_pick_panda",
    "mbm_table_under_pick_upright": "table_under_pick_panda",
    "mbm_box_upright": "box_panda",
}
# shortcut variants on the manifold: ConstrainedSettings fields each changes
SHORTCUTS: dict[str, dict[str, int]] = {
    "default": {},
    "none": {"shortcut_attempts": 0},  # the verified path as planned (OMPL's simplifier only)
    "corners": {"smoothing_passes": 1},  # plus one pass of corner cutting on the manifold
}
MBM_FRAME = "panda_hand"
MBM_CONE = np.deg2rad(2.0)  # [rad] the hand's z axis within 2 degrees of straight down
MBM_RAISE = (0.0, 0.05, 0.10, 0.15)  # [m] candidate raises of an end's hand position
END_ZONE = 0.1  # [rad] states this close to the start or goal do not count for min_clearance


@dataclass
class Run:
    scene: str
    space: str
    projection: str
    seed: int
    problem: str
    solved: bool
    time: float  # [s] plan() wall time; the time limit when unsolved
    planning_time: float
    simplify_time: float
    max_residual: float | None
    min_clearance: float | None  # [m] hull distance, moving links to obstacles
    recheck: bool | None
    path_length: float | None
    delta: str = "default"  # OMPL's geodesic step: "default" (the space's) or a number [rad]
    shortcut: str = "default"  # a SHORTCUTS variant
    checker: str = "plan"  # the collision checker of the constrained plan (--checkers)
    within_tolerance: bool | None = None
    unconstrained_length: float | None = None  # [rad] the same problem without the constraint
    length_ratio: float | None = None  # path_length / unconstrained_length
    infeasible: bool = False  # unsolved, and the planner proved no constrained path exists
    evidence: str = ""  # what separates start and goal (unsolved runs), if found
    error: str = ""


def _upright_target(robot, q: np.ndarray) -> np.ndarray:
    """The hand pose of q with its z axis turned straight down (x kept horizontal)."""
    T = Kinematics(robot).frame_pose(q, MBM_FRAME)
    x = T[:3, 0].copy()
    x[2] = 0.0
    x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-6 else np.array([1.0, 0.0, 0.0])
    z = np.array([0.0, 0.0, -1.0])
    out = np.eye(4)
    out[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    out[:3, 3] = T[:3, 3]
    return out


def hand_down(robot, angle: float = MBM_CONE) -> AxisConstraint:
    """The MBM upright constraint: the hand's z axis within `angle` [rad] of straight down."""
    return AxisConstraint(robot, MBM_FRAME, [0, 0, 1], [0, 0, -1], angle=angle, name="hand_down")


def mbm_upright_problems(root: str, family: str, count: int, seed: int = 0) -> list[Problem]:
    """Up to `count` problems of an MBM family with upright start and goal (IK), in order."""
    from planner.io.mbm import MbmSuite

    suite = MbmSuite(root)
    robot = suite.robot
    # bounded by iterations, not the clock: the same problems on a loaded machine
    ik = IkSolver(robot, MBM_FRAME, IkSettings(time_budget=5.0, iteration_budget=10_000, seed=seed))
    rng = np.random.default_rng(seed)
    out = []
    for index in suite.indices(family):
        if len(out) >= count:
            break
        p = suite.problem(family, index)
        checker = make_checker(robot, p.world)
        ends = []
        for q in (p.start, p.goal.q):
            found = None
            for dz in MBM_RAISE:  # the hand's position, raised until the upright hand fits
                T = _upright_target(robot, q)
                T[2, 3] += dz
                for k in range(6):
                    res = ik.solve(T, q if k == 0 else robot.space.random_configuration(rng))
                    if res.solved and robot.space.within_limits(res.q) and checker.is_valid(res.q):
                        found = res.q
                        break
                if found is not None:
                    break
            ends.append(found)
        if ends[0] is None or ends[1] is None:
            continue
        cone = hand_down(robot)
        out.append(Problem(robot, p.world, ends[0], ends[1], name=p.name, constraints=[cone]))
    return out


def interior_clearance(query: MovingClearanceQuery, robot, path: np.ndarray) -> float:
    """Smallest hull distance [m] of a moving link to an obstacle along the path's interior.

    States within `END_ZONE` of the start or the goal (joint-space L2) are left out: the
    ends are given, and no projection may move them.
    """
    states = interpolate_path(robot, path, 0.01)
    d0 = np.linalg.norm(robot.space.difference(states[0], states), axis=1)
    d1 = np.linalg.norm(robot.space.difference(states[-1], states), axis=1)
    inner = states[(d0 > END_ZONE) & (d1 > END_ZONE)]
    found = [query.nearest(q) for q in inner]
    return float(min((c.distance for c in found if c is not None), default=np.inf))


def plan_checker(problem: Problem, settings: PlanSettings, name: str = "plan"):
    """The collision checker `plan()` builds from `settings.motion`, or with the hierarchy
    forced on ("hierarchy") or off ("coal")."""
    m = settings.motion
    hierarchy = m.hierarchy if name == "plan" else name == "hierarchy"
    return make_checker(
        problem.robot, problem.world, m.backend, convex_hulls=m.convex_hulls, hierarchy=hierarchy
    )


def unconstrained_length(problem: Problem, settings: PlanSettings) -> float | None:
    """Path length [rad] of the same problem planned without its constraints (same seed),
    as `plan()` plans it (its default checker: compiled planning and simplification)."""
    free = Problem(problem.robot, problem.world, problem.start, problem.goal.q, name=problem.name)
    try:
        r = plan(free, replace(settings, constrained=ConstrainedSettings()))
    except PlannerError:
        return None
    return r.path_length if r.solved else None


def run_one(
    scene,
    problem,
    settings,
    cset,
    checker,
    query,
    delta="default",
    free=None,
    shortcut="default",
    checker_name="plan",
) -> Run:
    robot = problem.robot
    run = dict(
        delta=delta,
        shortcut=shortcut,
        checker=checker_name,
        unconstrained_length=free,
        scene=scene,
        space=cset.space,
        projection=cset.projection,
        seed=settings.seed,
        problem=problem.name,
        solved=False,
        time=settings.time_limit,
        planning_time=0.0,
        simplify_time=0.0,
        max_residual=None,
        min_clearance=None,
        recheck=None,
        path_length=None,
    )
    t0 = time.perf_counter()
    try:
        r = plan(problem, replace(settings, constrained=cset), checker=checker)
    except PlannerError as e:
        return Run(**run, error=str(e))
    wall = time.perf_counter() - t0
    run.update(planning_time=r.planning_time, simplify_time=r.simplify_time)
    if not r.solved:
        c = r.constrained
        infeasible = bool(c is not None and c.infeasible)
        evidence = c.evidence if c is not None and c.evidence else ""
        return Run(**run, infeasible=infeasible, evidence=evidence, error=r.message)
    run.update(
        solved=True,
        time=wall,
        max_residual=r.constrained.max_residual,
        min_clearance=interior_clearance(query, robot, r.path),
        recheck=recheck_path(robot, problem.world, r.path, step=0.005).valid,
        path_length=r.path_length,
        length_ratio=r.path_length / free if free else None,
    )
    return Run(**run, within_tolerance=r.constrained.within_tolerance)


def summarise(runs: list[Run]) -> dict:
    solved = [r for r in runs if r.solved]
    times = np.array([r.time for r in runs])
    return {
        "scene": runs[0].scene,
        "space": runs[0].space,
        "projection": runs[0].projection,
        "delta": runs[0].delta,
        "shortcut": runs[0].shortcut,
        "checker": runs[0].checker,
        "runs": len(runs),
        "infeasible": sum(r.infeasible for r in runs),
        "unsolved": sum(not r.solved and not r.infeasible for r in runs),
        "solved": len(solved),
        "success_rate": len(solved) / len(runs),
        "median_time": float(np.median(times)),
        "p95_time": float(np.percentile(times, 95)),
        "max_residual": max((r.max_residual for r in solved), default=None),
        "min_clearance": min((r.min_clearance for r in solved), default=None),
        "median_min_clearance": float(np.median([r.min_clearance for r in solved]))
        if solved
        else None,
        "recheck_passed": sum(bool(r.recheck) for r in solved),
        "within_tolerance": all(bool(r.within_tolerance) for r in solved),
        "median_path_length": float(np.median([r.path_length for r in solved])) if solved else None,
        "median_length_ratio": _median([r.length_ratio for r in solved]),
    }


def _median(values: list[float | None]) -> float | None:
    kept = [v for v in values if v is not None]
    return float(np.median(kept)) if kept else None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="runs per scene x space x projection")
    ap.add_argument("--json", metavar="OUT", help="write the summary records and the runs here")
    ap.add_argument("--scenes", nargs="*", default=None, help="subset of scenes (default: all)")
    ap.add_argument(
        "--spaces", nargs="*", default=[s.value for s in Space], help="constrained spaces"
    )
    ap.add_argument(
        "--projections",
        nargs="*",
        default=[p.value for p in Projection],
        help="projection variants",
    )
    ap.add_argument(
        "--deltas",
        nargs="*",
        default=["default"],
        help="OMPL geodesic steps [rad] to compare; 'default': the space's (constrained.DELTA)",
    )
    ap.add_argument(
        "--no-unconstrained",
        action="store_true",
        help="skip planning each problem without its constraint (no length ratio)",
    )
    ap.add_argument("--time-limit", type=float, default=10.0, help="[s] per run")
    ap.add_argument(
        "--shortcuts",
        nargs="*",
        default=["default"],
        choices=sorted(SHORTCUTS),
        help="shortcut variants on the manifold to compare (default: the planner's)",
    )
    ap.add_argument(
        "--checkers",
        nargs="*",
        default=["plan"],
        choices=["plan", "coal", "hierarchy"],
        help="collision checkers of the constrained plans: plan()'s (the settings': sphere "
        "covers in front of coal by default), coal alone, or behind sphere covers",
    )
    ap.add_argument(
        "--shortcut-attempts",
        type=int,
        default=None,
        help="at most this many geodesic shortcuts on each verified path (default: the planner's)",
    )
    ap.add_argument(
        "--mbm", default=os.path.join(ROOT, "..", "shared", "mbm", "panda"), help="MBM Panda folder"
    )
    args = ap.parse_args()

    cases: list[tuple[str, list[Problem], PlanSettings]] = []
    wanted = args.scenes
    for name in SCENES:
        if wanted and name not in wanted:
            continue
        spec = load_scene(os.path.join(ROOT, "scenes", f"{name}.yaml"))
        cases.append((name, [spec.problem], plan_settings(spec, time_limit=args.time_limit)))
    if os.path.isfile(os.path.join(args.mbm, "panda.urdf")):
        for name, family in MBM_FAMILIES.items():
            if wanted and name not in wanted:
                continue
            problems = mbm_upright_problems(args.mbm, family, args.seeds)
            if problems:
                cases.append((name, problems, PlanSettings(time_limit=args.time_limit)))
    else:
        print(f"(no MBM data at {args.mbm}: MBM scenes skipped)", file=sys.stderr)

    records, all_runs = [], []
    header = (
        f"{'scene':28s} {'space':13s} {'projection':10s} {'delta':>7s} {'shortcut':>8s} "
        f"{'checker':>9s} "
        f"{'solved':>7s} "
        f"{'infeas':>6s} {'unsolv':>6s} {'median s':>9s} "
        f"{'p95 s':>7s} {'max resid':>10s} {'min clear mm':>12s} {'med clear mm':>12s} "
        f"{'recheck':>8s} {'length':>7s} {'/free':>6s}"
    )
    print(header)
    print("-" * len(header))
    for name, problems, base in cases:
        robot = problems[0].robot
        checkers = {
            (id(p.world), c): plan_checker(p, base, c) for p in problems for c in args.checkers
        }
        queries = {id(p.world): MovingClearanceQuery(robot, p.world) for p in problems}
        free: dict[int, float | None] = {}
        if not args.no_unconstrained:
            for k in range(args.seeds):
                p = problems[k % len(problems)]
                free[k] = unconstrained_length(p, replace(base, seed=k))
        variants = product(
            args.spaces, args.projections, args.deltas, args.shortcuts, args.checkers
        )
        for space, projection, delta, shortcut, checker_name in variants:
            knobs = dict(SHORTCUTS[shortcut])
            if args.shortcut_attempts is not None and shortcut != "none":
                knobs["shortcut_attempts"] = args.shortcut_attempts
            cset = ConstrainedSettings(
                space=space,
                projection=projection,
                delta=None if delta == "default" else float(delta),
                **knobs,
            )
            runs = []
            for k in range(args.seeds):
                p = problems[k % len(problems)]
                settings = replace(base, seed=k)  # base carries --time-limit
                runs.append(
                    run_one(
                        name,
                        p,
                        settings,
                        cset,
                        checkers[(id(p.world), checker_name)],
                        queries[id(p.world)],
                        delta,
                        free.get(k),
                        shortcut,
                        checker_name,
                    )
                )
            rec = summarise(runs)
            records.append(rec)
            all_runs += runs
            mr = "-" if rec["max_residual"] is None else f"{rec['max_residual']:.2e}"
            mc = "-" if rec["min_clearance"] is None else f"{1e3 * rec['min_clearance']:.1f}"
            md = (
                "-"
                if rec["median_min_clearance"] is None
                else f"{1e3 * rec['median_min_clearance']:.1f}"
            )
            ln = rec["median_path_length"]
            ratio = rec["median_length_ratio"]
            print(
                f"{name:28s} {space:13s} {projection:10s} {delta:>7s} {shortcut:>8s} "
                f"{checker_name:>9s} "
                f"{rec['solved']:>3d}/{rec['runs']:<3d} "
                f"{rec['infeasible']:>6d} {rec['unsolved']:>6d} "
                f"{rec['median_time']:9.3f} {rec['p95_time']:7.3f} {mr:>10s} "
                f"{mc:>12s} {md:>12s} "
                f"{rec['recheck_passed']:>4d}/{rec['solved']:<3d} "
                f"{'-' if ln is None else f'{ln:.2f}':>7s} "
                f"{'-' if ratio is None else f'{ratio:.2f}':>6s}",
                flush=True,
            )
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump({"records": records, "runs": [asdict(r) for r in all_runs]}, f, indent=1)
            f.write("\n")
        print(f"wrote {args.json}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
