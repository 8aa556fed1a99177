"""Benchmark the IK methods on FK targets of uniformly random configurations, and IK families.

Targets are the poses of `--frame` at configurations drawn uniformly within the joint
limits; every call starts from the middle of the joint ranges and gets `--budget` seconds
(random restarts included). A result counts as solved only if an independent FK check
puts the frame within `--tolerance` of the target (|[dp; log3(R^T R*)]|) inside the
limits. Prints one row per method; `--json OUT` writes them (times in seconds).

    flock /tmp/planner-bench.lock python scripts/bench_ik.py --n 10000 --json out/ik.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np
import pinocchio as pin

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from planner.kinematics.families import FamilySampler, FamilySettings  # noqa: E402
from planner.kinematics.ik import METHODS, IkSettings, IkSolver  # noqa: E402
from planner.kinematics.kinematics import Kinematics
from planner.model.robot import Robot  # noqa: E402

DEFAULT_FRAMES = {"panda": "panda_link8"}  # the flange


def pose_error(robot: Robot, q: np.ndarray, frame: str, T: pin.SE3, position_only: bool) -> float:
    """|e| of FK(q) against T, from a fresh FK (independent of the solver's own error)."""
    M = Kinematics(robot).frame_placement(q, frame)
    dp = M.translation - T.translation
    if position_only:
        return float(np.linalg.norm(dp))
    return float(np.hypot(np.linalg.norm(dp), np.linalg.norm(pin.log3(M.rotation.T @ T.rotation))))


def bench_method(robot: Robot, frame: str, targets: list[pin.SE3], settings: IkSettings) -> dict:
    """Solve every target with one method; times are wall-clock per call [s]."""
    solver = IkSolver(robot, frame, settings)
    times, solved, iterations, restarts = [], 0, 0, 0
    cpu0 = time.process_time()
    wall0 = time.perf_counter()
    for T in targets:
        res = solver.solve(T.translation if settings.position_only else T)
        times.append(res.time)
        iterations += res.iterations
        restarts += res.restarts
        if (
            res.solved
            and robot.within_limits(res.q)
            and (
                pose_error(robot, res.q, frame, T, settings.position_only)
                <= settings.tolerance * (1 + 1e-9)
            )
        ):
            solved += 1
    t = np.array(times)
    wall = time.perf_counter() - wall0
    return {
        "solve_rate": solved / len(targets),
        "mean_time": float(t.mean()),
        "median_time": float(np.median(t)),
        "p95_time": float(np.percentile(t, 95)),
        "max_time": float(t.max()),
        "mean_iterations": iterations / len(targets),
        "mean_restarts": restarts / len(targets),
        "cpu_share": (time.process_time() - cpu0) / wall,  # < 1 when other processes took the CPU
    }


def bench_families(
    robot: Robot, frame: str, targets: list[pin.SE3], settings: FamilySettings
) -> dict:
    """Families per target, and a check that every solution is on target and within limits."""
    sampler = FamilySampler(robot, frame, settings)
    counts, times, bad = [], [], 0
    for T in targets:
        res = sampler.sample(T)
        counts.append(len(res.families))
        times.append(res.time)
        for f in res.families:
            for q in [f.representative, *f.members]:
                if (
                    not robot.within_limits(q, tol=0.0)
                    or pose_error(robot, q, frame, T, False) > settings.ik.tolerance
                ):
                    bad += 1
    c = np.array(counts)
    values, freq = np.unique(c, return_counts=True)
    return {
        "targets": len(targets),
        "median_families": float(np.median(c)),
        "mean_families": float(c.mean()),
        "distribution": {int(v): int(n) for v, n in zip(values, freq, strict=True)},
        "no_solution": int((c == 0).sum()),
        "invalid_solutions": bad,
        "mean_time": float(np.mean(times)),
        "median_time": float(np.median(times)),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="panda", help="example-robot-data robot (default panda)")
    ap.add_argument(
        "--frame", default=None, help="default: the flange for the Panda, else the tip frame"
    )
    ap.add_argument("--n", type=int, default=10000, help="IK targets (default 10000)")
    ap.add_argument("--methods", nargs="*", default=list(METHODS), help="default: all")
    ap.add_argument("--tolerance", type=float, default=1e-5, help="on |e| [m, rad] (default 1e-5)")
    ap.add_argument("--budget", type=float, default=5e-3, help="[s] per call (default 0.005)")
    ap.add_argument("--position-only", action="store_true", help="position targets only")
    ap.add_argument("--seed", type=int, default=0, help="targets' random seed (default 0)")
    ap.add_argument(
        "--families", type=int, default=200, help="targets for the family sampler (0: skip)"
    )
    ap.add_argument(
        "--family-samples", type=int, default=24, help="IK seeds per family target (default 24)"
    )
    ap.add_argument("--json", default=None, metavar="OUT", help="write the results here")
    args = ap.parse_args()

    robot = Robot.from_name(args.robot)
    frame = args.frame or DEFAULT_FRAMES.get(args.robot, robot.tip_frame)
    rng = np.random.default_rng(args.seed)
    targets = [
        Kinematics(robot).frame_placement(robot.random_configuration(rng), frame)
        for _ in range(args.n)
    ]
    kind = "position" if args.position_only else "full pose"
    print(
        f"{args.robot} {frame}: {args.n} FK targets ({kind}), tolerance {args.tolerance:g}, "
        f"budget {args.budget * 1e3:g} ms, seed: mid-range"
    )
    print(
        f"{'method':8s} {'solved':>9s} {'mean ms':>9s} {'median ms':>10s} {'p95 ms':>8s} "
        f"{'iters':>7s} {'restarts':>9s} {'cpu':>5s}"
    )
    results: dict[str, dict] = {}
    for name in args.methods:
        settings = IkSettings(
            method=name,
            tolerance=args.tolerance,
            time_budget=args.budget,
            position_only=args.position_only,
            seed=args.seed,
        )
        r = bench_method(robot, frame, targets, settings)
        results[name] = r
        print(
            f"{name:8s} {r['solve_rate'] * 100:8.2f}% {r['mean_time'] * 1e3:9.3f} "
            f"{r['median_time'] * 1e3:10.3f} {r['p95_time'] * 1e3:8.3f} "
            f"{r['mean_iterations']:7.1f} {r['mean_restarts']:9.2f} {r['cpu_share']:5.2f}",
            flush=True,
        )
    best = max(results, key=lambda m: (results[m]["solve_rate"], -results[m]["mean_time"]))
    print(f"best: {best}")
    out: dict = {
        "robot": args.robot,
        "frame": frame,
        "n": args.n,
        "tolerance": args.tolerance,
        "time_budget": args.budget,
        "position_only": args.position_only,
        "seed": args.seed,
        "methods": results,
        "best": best,
    }
    if args.families and not args.position_only:
        frng = np.random.default_rng(args.seed + 1)
        ftargets = [
            Kinematics(robot).frame_placement(robot.random_configuration(frng), frame)
            for _ in range(args.families)
        ]
        fs = FamilySettings(
            samples=args.family_samples,
            seed=args.seed,
            ik=IkSettings(tolerance=args.tolerance, restarts=False),
        )
        f = bench_families(robot, frame, ftargets, fs)
        out["families"] = f
        dist = ", ".join(f"{k}: {v}" for k, v in f["distribution"].items())
        print(
            f"families over {f['targets']} targets: median {f['median_families']:g}, "
            f"mean {f['mean_families']:.2f}; distribution {{{dist}}}; "
            f"invalid solutions {f['invalid_solutions']}; "
            f"median {f['median_time'] * 1e3:.0f} ms per target"
        )
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2)
            fh.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
