"""Trajectory benchmark on MBM Panda paths: our certified time parameterisation vs TOPP-RA.

For every solved problem the planner's path is time-parameterised (time-optimal under
velocity and acceleration limits, certified blends) and, with `--jerk`, jerk-limited
(Ruckig, stops at every waypoint). Each trajectory is sampled every 1 ms: the largest
velocity, acceleration and jerk ratio to its limit (jerk by finite differences of the
accelerations), whether it starts and ends at rest, and whether its sampled positions
pass the independent re-check (python-fcl, exact meshes, 0.005 rad steps). The same
waypoints go through TOPP-RA as mplib does it (`SplineInterpolator` over uniform `ss`,
`ParametrizeConstAccel`): its duration, time, ratios, and whether its curve clips.
TOPP-RA is in the `bench` extra (`pip install -e '.[bench]'`; the `test` extra has it).

    python scripts/bench_trajectory.py --mbm ../shared/mbm/panda --per-scene 15 --json traj.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from dataclasses import asdict, dataclass

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

try:
    import toppra
    import toppra.algorithm
    import toppra.constraint
except ModuleNotFoundError:
    sys.exit("bench_trajectory.py compares against TOPP-RA: pip install -e '.[bench]'")

from planner.collision import make_checker  # noqa: E402
from planner.io.joint_limits import read_joint_limits  # noqa: E402
from planner.io.mbm import MbmSuite  # noqa: E402
from planner.planning import PlanSettings, plan, recheck_path  # noqa: E402
from planner.trajectory import (  # noqa: E402
    Method,
    TrajectorySettings,
    robot_limits,
    time_parameterize,
)

ROOT = os.path.join(os.path.dirname(__file__), "..")
LIMITS = os.path.join(ROOT, "scenes", "limits", "panda_joint_limits.yaml")  # Franka's
DT = 0.001  # [s] dense sampling


@dataclass
class Row:
    scene: str
    index: int
    waypoints: int = 0
    ours_ms: float = np.nan
    ours_cpu_ms: float = np.nan
    ours_duration: float = np.nan
    v_ratio: float = np.nan
    a_ratio: float = np.nan
    at_rest: bool = False
    recheck: bool = False
    blends: int = 0
    tightened: int = 0
    stops: int = 0
    queries: int = 0
    toppra_ms: float = np.nan
    toppra_duration: float = np.nan
    toppra_v_ratio: float = np.nan
    toppra_a_ratio: float = np.nan
    toppra_clips: bool = False
    jerk_ms: float = np.nan
    jerk_duration: float = np.nan
    jerk_v_ratio: float = np.nan
    jerk_a_ratio: float = np.nan
    jerk_j_ratio: float = np.nan
    jerk_recheck: bool = False
    error: str = ""


def ratios(t, q, v, a, lim) -> tuple[float, float, float]:
    """Largest |v|/v_max, |a|/a_max and finite-difference |jerk|/j_max over the samples."""
    jerk = np.diff(a, axis=0) / np.diff(t)[:, None]
    return (
        float(np.max(np.abs(v) / lim.velocity)),
        float(np.max(np.abs(a) / lim.acceleration)),
        float(np.max(np.abs(jerk) / lim.jerk)) if len(jerk) else 0.0,
    )


def ours(row: Row, robot, world, path, lim, checker, method: Method) -> None:
    """Time-parameterise `path`, sample it every ms, re-check it; fill `row`."""
    settings = TrajectorySettings(method=method)
    t0, c0 = time.perf_counter(), time.thread_time()
    traj = time_parameterize(robot, path, lim, checker=checker, settings=settings)
    ms, cpu = (time.perf_counter() - t0) * 1e3, (time.thread_time() - c0) * 1e3
    s = traj.sample(traj.times(DT))
    vr, ar, jr = ratios(s.time, s.positions, s.velocities, s.accelerations, lim)
    ok = recheck_path(robot, world, s.positions, step=0.005).valid
    if method is Method.JERK_LIMITED:
        row.jerk_ms, row.jerk_duration, row.jerk_recheck = ms, traj.duration, ok
        row.jerk_v_ratio, row.jerk_a_ratio, row.jerk_j_ratio = vr, ar, jr
        return
    row.ours_cpu_ms = cpu
    row.ours_ms, row.ours_duration, row.v_ratio, row.a_ratio, row.recheck = (
        ms,
        traj.duration,
        vr,
        ar,
        ok,
    )
    row.at_rest = bool(np.abs(s.velocities[[0, -1]]).max() <= 1e-9)  # zero speed at both ends
    c = traj.certification
    row.blends, row.tightened, row.stops, row.queries = c.arcs, c.tightened, c.stops, c.queries


def with_toppra(row: Row, robot, world, path, lim) -> None:
    """TOPP-RA on the same waypoints, as mplib calls it; fill `row`."""
    t0 = time.perf_counter()
    spline = toppra.SplineInterpolator(np.linspace(0, 1, len(path)), path)
    instance = toppra.algorithm.TOPPRA(
        [
            toppra.constraint.JointVelocityConstraint(lim.velocity),
            toppra.constraint.JointAccelerationConstraint(lim.acceleration),
        ],
        spline,
        parametrizer="ParametrizeConstAccel",
    )
    jt = instance.compute_trajectory()
    row.toppra_ms = (time.perf_counter() - t0) * 1e3
    if jt is None:
        row.error = "toppra failed"
        return
    row.toppra_duration = float(jt.duration)
    t = np.r_[np.arange(0.0, jt.duration, DT), jt.duration]
    q, v, a = jt(t), jt(t, 1), jt(t, 2)
    row.toppra_v_ratio, row.toppra_a_ratio, _ = ratios(t, q, v, a, lim)
    row.toppra_clips = not recheck_path(robot, world, q, step=0.005).valid


def run_problem(suite, scene: str, index: int, args, spec) -> Row:
    """Plan one problem and time its path both ways."""
    row = Row(scene, index)
    problem = suite.problem(scene, index)
    res = plan(problem, PlanSettings(time_limit=args.time_limit, seed=args.seed))
    if not res.solved:
        row.error = f"not solved: {res.message}"
        return row
    robot, world = problem.robot, problem.world
    lim = robot_limits(robot, spec)
    checker = make_checker(robot, world)  # built before the clock, as plan() does
    row.waypoints = len(res.path)
    ours(row, robot, world, res.path, lim, checker, Method.TIME_OPTIMAL)
    with_toppra(row, robot, world, res.path, lim)
    if args.jerk:
        ours(row, robot, world, res.path, lim, checker, Method.JERK_LIMITED)
    return row


def _q(values, p) -> float:
    values = [v for v in values if np.isfinite(v)]
    return float(np.percentile(values, p)) if values else float("nan")


def stats(rows: list[Row]) -> dict:
    """Summary of one scene (or all)."""
    ok = [r for r in rows if np.isfinite(r.ours_duration) and np.isfinite(r.toppra_duration)]
    ratio = [r.ours_duration / r.toppra_duration for r in ok]
    jratio = [r.jerk_duration / r.toppra_duration for r in ok if np.isfinite(r.jerk_duration)]
    return {
        "problems": len(rows),
        "timed": len(ok),
        "median_ms": _q([r.ours_ms for r in ok], 50),
        "p95_ms": _q([r.ours_ms for r in ok], 95),
        "median_cpu_ms": _q([r.ours_cpu_ms for r in ok], 50),
        "p95_cpu_ms": _q([r.ours_cpu_ms for r in ok], 95),
        "median_duration_ratio": _q(ratio, 50),
        "max_duration_ratio": max(ratio, default=float("nan")),
        "within_1.1x": sum(x <= 1.1 for x in ratio),
        "max_v_ratio": max((r.v_ratio for r in ok), default=float("nan")),
        "max_a_ratio": max((r.a_ratio for r in ok), default=float("nan")),
        "at_rest": sum(r.at_rest for r in ok),
        "recheck_pass": sum(r.recheck for r in ok),
        "stops": sum(r.stops for r in ok),
        "tightened": sum(r.tightened for r in ok),
        "toppra_median_ms": _q([r.toppra_ms for r in ok], 50),
        "toppra_max_v_ratio": max((r.toppra_v_ratio for r in ok), default=float("nan")),
        "toppra_max_a_ratio": max((r.toppra_a_ratio for r in ok), default=float("nan")),
        "toppra_clips": sum(r.toppra_clips for r in ok),
        "jerk_median_ms": _q([r.jerk_ms for r in ok], 50),
        "jerk_median_duration_ratio": _q(jratio, 50),
        "jerk_max_j_ratio": max(
            (r.jerk_j_ratio for r in ok if np.isfinite(r.jerk_j_ratio)), default=float("nan")
        ),
        "jerk_recheck_pass": sum(r.jerk_recheck for r in ok if np.isfinite(r.jerk_duration)),
    }


COLUMNS = (
    ("scene", "{:<22}"),
    ("timed", "{:>6}"),
    ("median_ms", "{:>8.1f}"),
    ("p95_ms", "{:>8.1f}"),
    ("median_cpu_ms", "{:>8.1f}"),
    ("p95_cpu_ms", "{:>8.1f}"),
    ("median_duration_ratio", "{:>7.3f}"),
    ("max_duration_ratio", "{:>7.3f}"),
    ("max_v_ratio", "{:>8.4f}"),
    ("max_a_ratio", "{:>8.4f}"),
    ("at_rest", "{:>6}"),
    ("recheck_pass", "{:>6}"),
    ("stops", "{:>6}"),
    ("toppra_median_ms", "{:>8.1f}"),
    ("toppra_max_v_ratio", "{:>8.4f}"),
    ("toppra_max_a_ratio", "{:>8.4f}"),
    ("toppra_clips", "{:>6}"),
)
HEAD = ("scene", "n", "ms med", "ms p95", "cpu med", "cpu p95", "T/Ttop", "max", "v/vmax",
        "a/amax", "rest", "clean", "stops", "top ms", "top v", "top a", "clips")  # fmt: skip


def print_table(summary: dict) -> None:
    """The per-scene table and, with --jerk, the jerk-limited line."""
    widths = [len(f.format(*(["x"] if "<" in f else [0]))) for _, f in COLUMNS]
    print(
        "".join(
            f"{h:>{w}}" if i else f"{h:<{w}}"
            for i, (h, w) in enumerate(zip(HEAD, widths, strict=True))
        )
    )
    for name, st in list(summary["per_scene"].items()) + [("ALL", summary)]:
        print("".join(f.format(name if k == "scene" else st[k]) for k, f in COLUMNS))
    if np.isfinite(summary["jerk_median_ms"]):
        print(
            f"jerk-limited: median {summary['jerk_median_ms']:.2f} ms, duration "
            f"{summary['jerk_median_duration_ratio']:.3f} x TOPP-RA (median), max jerk ratio "
            f"{summary['jerk_max_j_ratio']:.4f}, re-check {summary['jerk_recheck_pass']}"
            f"/{summary['timed']}"
        )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mbm", default="../shared/mbm/panda", help="MBM Panda folder")
    ap.add_argument("--per-scene", type=int, default=15, help="problems per scene (max 100)")
    ap.add_argument("--scenes", nargs="*", default=None, help="scene families (default: all 7)")
    ap.add_argument("--time-limit", type=float, default=10.0, help="[s] planning, per problem")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--limits", default=LIMITS, help="MoveIt joint_limits.yaml")
    ap.add_argument("--jerk", action="store_true", help="also the jerk-limited method")
    ap.add_argument("--json", default=None, help="write the summary and rows here")
    ap.add_argument("--quiet", action="store_true", help="no per-problem lines")
    args = ap.parse_args()
    warnings.simplefilter("ignore")  # toppra's and ours about defaults: the limits file has all
    toppra.setup_logging("WARNING")
    suite = MbmSuite(args.mbm)
    spec = read_joint_limits(args.limits)
    rows: list[Row] = []
    wall = time.perf_counter()
    for scene in args.scenes or suite.scene_names():
        for index in suite.indices(scene)[: args.per_scene]:
            row = run_problem(suite, scene, index, args, spec)
            rows.append(row)
            if not args.quiet:
                print(
                    f"{scene} {index:04d} n={row.waypoints} ours={row.ours_ms:.1f}ms "
                    f"(cpu {row.ours_cpu_ms:.1f}ms) "
                    f"T={row.ours_duration:.3f}s toppra={row.toppra_duration:.3f}s "
                    f"v={row.v_ratio:.4f} a={row.a_ratio:.4f} clean={row.recheck} "
                    f"toppra_clips={row.toppra_clips} stops={row.stops} {row.error}",
                    flush=True,
                )
    summary = stats(rows)
    summary["per_scene"] = {
        s: stats([r for r in rows if r.scene == s]) for s in dict.fromkeys(r.scene for r in rows)
    }
    summary["wall_time"] = time.perf_counter() - wall
    print_table(summary)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"summary": summary, "rows": [asdict(r) for r in rows]}, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
