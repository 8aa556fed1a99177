"""Benchmark the IK methods on FK targets of uniformly random configurations, and IK families.

Targets are the poses of `--frame` at configurations drawn uniformly within the joint
limits; every call starts from the middle of the joint ranges and gets `--budget` seconds
(random restarts included). A result counts as solved only if an independent FK check
puts the frame within `--tolerance` of the target (|[dp; log3(R^T R*)]|) inside the
limits. Prints one row per method; `--json OUT` writes them (times in seconds).

    flock /work/.bench.lock python scripts/bench_ik.py --n 10000 --json out/ik.json

With `--peer tracik` it runs this planner's default IK (and, with `--python`, the Python
loop of the same method) beside TRAC-IK (pytracik, the `bench` extra) on the same targets,
target by target (the order alternating), from the same mid-range seed, with the same
acceptance: a fresh Pinocchio FK within |dp| <= tol [m] and |dtheta| <= tol [rad], inside
the joint limits. TRAC-IK gets `epsilon = tol / sqrt(6)` (its own test is per component of
the twist) and the URDF's joint limits (pytracik reads some URDFs' limits wrong, e.g.
[0, 0] where a `<safety_controller>` tag is present); its chain runs from the parent
link of the group's first joint to the frame, and its targets are given in that link.
Several `--robot` names run one after the other.

    flock /work/.bench.lock python scripts/bench_ik.py --peer tracik --n 10000 \\
        --robot panda xarm7 baxter pr2 --json out/ik_tracik.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace

import numpy as np
import pinocchio as pin

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

try:  # the benchmark extra: never a dependency of the planner
    import pytracik
except ImportError:
    pytracik = None

from planner.kinematics.families import FamilySampler, FamilySettings  # noqa: E402
from planner.kinematics.ik import METHODS, IkSettings, IkSolver  # noqa: E402
from planner.kinematics.kinematics import Kinematics  # noqa: E402
from planner.model.robot import Robot  # noqa: E402
from planner.model.spatial import quat_xyzw_from_matrix  # noqa: E402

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
            and robot.space.within_limits(res.q)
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
                    not robot.space.within_limits(q, tol=0.0)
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


def fk_accepts(kin: Kinematics, frame_id: int, q, T: pin.SE3, tol: float) -> bool:
    """A fresh Pinocchio FK within |dp| <= tol and |dtheta| <= tol, and q inside the limits."""
    robot = kin.robot
    q = np.asarray(q, dtype=float)
    if (
        q.shape != (robot.dof,)
        or not np.all(np.isfinite(q))
        or not robot.space.within_limits(q, 0.0)
    ):
        return False
    pin.forwardKinematics(kin.model, kin.data, robot.space.q_pin(q))
    kin.invalidate()
    M = pin.updateFramePlacement(kin.model, kin.data, frame_id)
    dp = np.linalg.norm(M.translation - T.translation)
    return bool(dp <= tol and np.linalg.norm(pin.log3(M.rotation.T @ T.rotation)) <= tol)


class TracIkPeer:
    """TRAC-IK (pytracik) on the chain from the group's first joint's parent link to `frame`."""

    name = "TRAC-IK Speed"

    def __init__(self, robot: Robot, frame: str, tolerance: float, budget: float):
        if pytracik is None:
            raise SystemExit("--peer tracik needs pytracik (pip install -e '.[bench]')")
        fm = robot.full_model
        first = fm.frames[fm.getFrameId(robot.joint_names[0])]
        self.base = fm.frames[first.parentFrame].name
        with open(robot.urdf_path, encoding="utf-8") as fh:
            urdf = fh.read()
        self.ik = pytracik.ik
        self.solver = pytracik.TRAC_IK(
            self.base, frame, urdf, budget, tolerance / np.sqrt(6), pytracik.SolveType.Speed
        )
        if pytracik.get_num_joints(self.solver) != robot.dof:
            raise SystemExit(f"TRAC-IK's chain {self.base} -> {frame} is not the group's joints")
        lower = np.array(pytracik.get_joint_lower_bounds(self.solver))
        upper = np.array(pytracik.get_joint_upper_bounds(self.solver))
        # the URDF's limits; continuous joints keep TRAC-IK's own (+-FLT_MAX, wrapped by it)
        lower = np.where(robot.space.continuous, lower, robot.space.lower)
        upper = np.where(robot.space.continuous, upper, robot.space.upper)
        pytracik.set_joint_limits(self.solver, lower, upper)
        # targets are given in the base link (fixed: it is upstream of every group joint)
        self.T_base = Kinematics(robot).frame_placement(robot.space.neutral(), self.base)

    def prepare(self, T: pin.SE3) -> tuple:
        """The call's arguments (outside the timed call: the quaternion, the base frame)."""
        L = self.T_base.actInv(T)
        x, y, z = L.translation
        qx, qy, qz, qw = quat_xyzw_from_matrix(L.rotation)
        return (float(x), float(y), float(z), float(qx), float(qy), float(qz), float(qw))

    def solve(self, seed: np.ndarray, args: tuple) -> np.ndarray | None:
        """The timed call; a solution (dof,) or None."""
        r = self.ik(self.solver, seed, *args)
        return np.asarray(r[1:], dtype=float) if r[0] >= 0 else None


def _summary(times: list[float], solved: int, n: int, extra: dict) -> dict:
    t = np.array(times)
    return {
        "solve_rate": solved / n,
        "solved": solved,
        "mean_time": float(t.mean()),
        "median_time": float(np.median(t)),
        "p95_time": float(np.percentile(t, 95)),
        "max_time": float(t.max()),
        **extra,
    }


def side_by_side(
    robot: Robot, frame: str, targets: list[pin.SE3], args: argparse.Namespace
) -> dict:
    """This planner's default IK (and the Python loop) and TRAC-IK, target by target."""
    settings = IkSettings(tolerance=args.tolerance, time_budget=args.budget, seed=args.seed)
    ours = {"ours": IkSolver(robot, frame, settings)}
    if args.python:
        ours["ours, Python loop"] = IkSolver(robot, frame, replace(settings, compiled=False))
    peer = TracIkPeer(robot, frame, args.tolerance, args.budget)
    kin = Kinematics(robot)
    fid = robot.frame_id(frame)
    seed = robot.space.neutral()
    names = [*ours, peer.name]
    times: dict[str, list[float]] = {k: [] for k in names}
    solved = dict.fromkeys(names, 0)
    iterations = dict.fromkeys(ours, 0)
    load0 = os.getloadavg()
    cpu0, wall0 = time.process_time(), time.perf_counter()
    for i, T in enumerate(targets):
        call = peer.prepare(T)
        order = names if i % 2 == 0 else names[::-1]
        for name in order:
            if name == peer.name:
                t0 = time.perf_counter()
                q = peer.solve(seed, call)
                times[name].append(time.perf_counter() - t0)
                ok = q is not None and fk_accepts(kin, fid, q, T, args.tolerance)
            else:
                t0 = time.perf_counter()
                res = ours[name].solve(T, seed)
                times[name].append(time.perf_counter() - t0)
                iterations[name] += res.iterations
                ok = res.solved and fk_accepts(kin, fid, res.q, T, args.tolerance)
            solved[name] += int(bool(ok))
    cpu_share = (time.process_time() - cpu0) / (time.perf_counter() - wall0)
    load1 = os.getloadavg()
    n = len(targets)
    rows = {
        name: _summary(
            times[name],
            solved[name],
            n,
            {"mean_iterations": iterations[name] / n} if name in iterations else {},
        )
        for name in names
    }
    return {
        "robot": robot.name,
        "frame": frame,
        "tracik_base": peer.base,
        "n": n,
        "rows": rows,
        "cpu_share": cpu_share,
        "load_before": list(load0),
        "load_after": list(load1),
    }


def print_side_by_side(r: dict) -> None:
    print(
        f"{r['robot']} {r['frame']} (TRAC-IK from {r['tracik_base']}): {r['n']} targets; "
        f"load {r['load_before'][0]:.2f} -> {r['load_after'][0]:.2f}, cpu {r['cpu_share']:.2f}"
    )
    print(f"  {'solver':20s} {'solved':>9s} {'mean ms':>9s} {'median ms':>10s} {'p95 ms':>8s}")
    for name, row in r["rows"].items():
        print(
            f"  {name:20s} {row['solve_rate'] * 100:8.2f}% {row['mean_time'] * 1e3:9.3f} "
            f"{row['median_time'] * 1e3:10.3f} {row['p95_time'] * 1e3:8.3f}",
            flush=True,
        )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--robot",
        nargs="+",
        default=["panda"],
        help="example-robot-data robot(s) (default panda; several with --peer)",
    )
    ap.add_argument(
        "--frame", default=None, help="default: the flange for the Panda, else the tip frame"
    )
    ap.add_argument("--peer", choices=["tracik"], help="run side by side with this peer")
    ap.add_argument(
        "--python", action="store_true", help="with --peer: also the Python loop of the method"
    )
    ap.add_argument("--n", type=int, default=10000, help="IK targets (default 10000)")
    ap.add_argument("--methods", nargs="*", default=list(METHODS), help="default: all")
    ap.add_argument("--tolerance", type=float, default=1e-5, help="on |e| [m, rad] (default 1e-5)")
    ap.add_argument("--budget", type=float, default=5e-3, help="[s] per call (default 0.005)")
    ap.add_argument(
        "--iteration-budget",
        type=int,
        default=None,
        help="without --peer: bound each call by iterations instead of time (independent "
        "of the machine's load)",
    )
    ap.add_argument("--python-loop", action="store_true", help="without --peer: the Python IK loop")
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
    if args.peer:
        if args.iteration_budget is not None:
            raise SystemExit("--iteration-budget is not for side-by-side runs: both get time")
        return run_side_by_side(args)
    if len(args.robot) != 1:
        raise SystemExit("several robots only with --peer")
    robot = Robot.from_name(args.robot[0])
    frame = args.frame or DEFAULT_FRAMES.get(args.robot[0], robot.tip_frame)
    targets = fk_targets(robot, frame, args.n, args.seed)
    kind = "position" if args.position_only else "full pose"
    budget = (
        f"{args.budget * 1e3:g} ms"
        if args.iteration_budget is None
        else f"{args.iteration_budget} iterations"
    )
    loop = "Python loop" if args.python_loop else "compiled loop"
    print(
        f"{args.robot[0]} {frame}: {args.n} FK targets ({kind}), tolerance {args.tolerance:g}, "
        f"budget {budget} per call, {loop}, seed: mid-range"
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
            time_budget=args.budget if args.iteration_budget is None else 60.0,
            iteration_budget=args.iteration_budget,
            position_only=args.position_only,
            seed=args.seed,
            compiled=not args.python_loop,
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
        "robot": args.robot[0],
        "frame": frame,
        "n": args.n,
        "tolerance": args.tolerance,
        "time_budget": args.budget,
        "iteration_budget": args.iteration_budget,
        "compiled": not args.python_loop,
        "position_only": args.position_only,
        "seed": args.seed,
        "methods": results,
        "best": best,
    }
    if args.families and not args.position_only:
        frng = np.random.default_rng(args.seed + 1)
        ftargets = [
            Kinematics(robot).frame_placement(robot.space.random_configuration(frng), frame)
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
    write(args.json, out)
    return 0


def write(path: str | None, out: dict) -> None:
    if path:
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        with open(path, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2)
            fh.write("\n")


def fk_targets(robot: Robot, frame: str, n: int, seed: int) -> list[pin.SE3]:
    """Poses of `frame` at n configurations drawn uniformly within the limits."""
    rng = np.random.default_rng(seed)
    kin = Kinematics(robot)
    return [kin.frame_placement(robot.space.random_configuration(rng), frame) for _ in range(n)]


def run_side_by_side(args: argparse.Namespace) -> int:
    print(
        f"side by side, {args.n} FK targets per robot, |dp| <= {args.tolerance:g} m and "
        f"|dtheta| <= {args.tolerance:g} rad, budget {args.budget * 1e3:g} ms, seed: mid-range"
    )
    out = {
        "peer": args.peer,
        "n": args.n,
        "tolerance": args.tolerance,
        "time_budget": args.budget,
        "seed": args.seed,
        "robots": {},
    }
    for name in args.robot:
        robot = Robot.from_name(name)
        frame = args.frame or DEFAULT_FRAMES.get(name, robot.tip_frame)
        targets = fk_targets(robot, frame, args.n, args.seed)
        r = side_by_side(robot, frame, targets, args)
        print_side_by_side(r)
        out["robots"][name] = r
    write(args.json, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
