"""Side by side with RoboPlan: planning + simplification on MBM Panda problems, both re-checked.

RoboPlan (C++ RRT-Connect and path shortcutter on Pinocchio and coal) runs in its own
venv, never a dependency of this package: `python -m venv /work/venvs/roboplan &&
/work/venvs/roboplan/bin/pip install roboplan==0.7.0`. Its interpreter runs
`roboplan_worker.py`, which takes each problem as a JSON line; problems alternate
between the two planners, so both see the same machine load. Every returned path of
both is re-checked independently (python-fcl, exact meshes, `--recheck-step` rad).
Times are those of the calls that plan and simplify (scene set-up excluded, for both).
Prints a table; `--json OUT` writes the summary and every run.

    python scripts/bench_peers.py --mbm ../shared/mbm/panda --per-scene 10
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import subprocess
import sys
from dataclasses import asdict, dataclass

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from planner.collision import make_checker  # noqa: E402
from planner.io.mbm import MbmSuite  # noqa: E402
from planner.planning import plan  # noqa: E402
from planner.planning.motion import path_length  # noqa: E402
from planner.planning.settings import PlanSettings  # noqa: E402
from planner.planning.verify import recheck_path  # noqa: E402
from planner.world.shapes import Box, Cylinder, Sphere  # noqa: E402

WORKER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "roboplan_worker.py")


@dataclass
class Run:
    planner: str
    scene: str
    index: int
    solved: bool
    valid: bool
    time: float  # [s] planning + simplification
    plan_time: float  # [s]
    length: float  # [rad]
    error: str = ""


def _obstacles(world) -> list[dict]:
    out = []
    for o in world.obstacles:
        s = o.shape
        if isinstance(s, Box):
            kind, size = "box", list(s.size)
        elif isinstance(s, Sphere):
            kind, size = "sphere", [s.radius]
        elif isinstance(s, Cylinder):
            kind, size = "cylinder", [s.radius, s.length]
        else:
            raise ValueError(f"obstacle {o.name}: {type(s).__name__} is not sent to RoboPlan")
        out.append({"name": o.name, "kind": kind, "size": size, "pose": o.pose.tolist()})
    return out


def _valid(world, checker, step: float, path: np.ndarray) -> bool:
    """The independent re-check of a path (python-fcl, exact meshes)."""
    return recheck_path(checker.robot, world, path, step=step, checker=checker).valid


class RoboPlan:
    """The worker process in RoboPlan's venv."""

    def __init__(self, python: str, suite: MbmSuite):
        if not os.path.exists(python):
            raise SystemExit(
                f"RoboPlan's interpreter {python} not found: python -m venv /work/venvs/roboplan "
                "&& /work/venvs/roboplan/bin/pip install roboplan==0.7.0"
            )
        self.proc = subprocess.Popen(
            [python, WORKER], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        robot = suite.robot
        ok = self.ask(
            {
                "robot": {
                    "urdf": suite.urdf,
                    "srdf": suite.srdf,
                    "package_paths": [suite.root],
                    "joints": list(robot.joint_names),
                }
            }
        )
        if not ok.get("ok"):
            raise SystemExit(f"RoboPlan worker: {ok.get('error')}")

    def ask(self, req: dict) -> dict:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(json.dumps(req) + "\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mbm", default="../shared/mbm/panda", help="MBM Panda folder")
    ap.add_argument("--per-scene", type=int, default=10, help="problems 1..N of each scene")
    ap.add_argument("--scenes", nargs="*", default=None, help="scene families (default: all)")
    ap.add_argument("--roboplan-python", default="/work/venvs/roboplan/bin/python")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=10.0, help="[s] per problem, both")
    ap.add_argument("--roboplan-step", type=float, default=0.05, help="[rad] its edge checks")
    ap.add_argument("--roboplan-range", type=float, default=None, help="[rad] its extension")
    ap.add_argument("--shortcut-iters", type=int, default=100, help="RoboPlan's shortcut iters")
    ap.add_argument("--recheck-step", type=float, default=0.005, help="[rad] re-check step")
    ap.add_argument("--json", default=None, help="write the summary here")
    ap.add_argument("--quiet", action="store_true", help="no per-problem lines")
    args = ap.parse_args()

    suite = MbmSuite(args.mbm)
    robot = suite.robot
    peer = RoboPlan(args.roboplan_python, suite)
    settings = PlanSettings(time_limit=args.time_limit, seed=args.seed)
    runs: list[Run] = []
    for scene in args.scenes or suite.scene_names():
        for index in suite.indices(scene)[: args.per_scene]:
            problem = suite.problem(scene, index)
            fcl = make_checker(robot, problem.world, "python-fcl")
            valid = functools.partial(_valid, problem.world, fcl, args.recheck_step)
            res = plan(problem, settings)
            ours = Run(
                "ours",
                scene,
                index,
                res.solved,
                res.solved and valid(res.path),
                res.planning_time + res.simplify_time,
                res.planning_time,
                res.path_length if res.solved else np.nan,
            )
            out = peer.ask(
                {
                    "obstacles": _obstacles(problem.world),
                    "start": problem.start.tolist(),
                    "goal": problem.goal.q.tolist(),
                    "seed": args.seed,
                    "time_limit": args.time_limit,
                    "step": args.roboplan_step,
                    "range": args.roboplan_range,
                    "shortcut_iters": args.shortcut_iters,
                }
            )
            if "error" in out:
                theirs = Run("roboplan", scene, index, False, False, np.nan, np.nan, np.nan)
                theirs.error = out["error"]
            else:
                path = np.array(out["path"], dtype=float).reshape(-1, robot.dof)
                solved = bool(out["solved"]) and len(path) > 0
                theirs = Run(
                    "roboplan",
                    scene,
                    index,
                    solved,
                    solved and valid(path),
                    out["plan_time"] + out["shortcut_time"],
                    out["plan_time"],
                    path_length(robot, path) if solved else np.nan,
                )
            runs += [ours, theirs]
            if not args.quiet:
                print(
                    f"{scene} {index:04d}  ours {ours.time * 1e3:7.1f} ms valid={ours.valid} "
                    f"L={ours.length:.2f}  roboplan {theirs.time * 1e3:7.1f} ms "
                    f"valid={theirs.valid} L={theirs.length:.2f} {theirs.error}",
                    flush=True,
                )
    peer.close()
    summary = summarise(runs)
    print_table(summary)
    if args.json:
        summary["args"] = vars(args)
        summary["runs"] = [asdict(r) for r in runs]
        with open(args.json, "w") as f:
            json.dump(summary, f, indent=2, default=float)
    return 0


def _stats(runs: list[Run]) -> dict:
    solved = [r for r in runs if r.solved]

    def med(xs):
        return float(np.median(xs)) if xs else float("nan")

    return {
        "problems": len(runs),
        "solved": len(solved),
        "valid": sum(r.valid for r in runs),
        "median_time": med([r.time for r in solved]),
        "median_plan_time": med([r.plan_time for r in solved]),
        "median_length": med([r.length for r in solved]),
    }


def summarise(runs: list[Run]) -> dict:
    out = {p: _stats([r for r in runs if r.planner == p]) for p in ("ours", "roboplan")}
    ours = {(r.scene, r.index): r for r in runs if r.planner == "ours"}
    theirs = {(r.scene, r.index): r for r in runs if r.planner == "roboplan"}
    both = [k for k in ours if ours[k].solved and theirs[k].solved]
    out["faster"] = sum(ours[k].time < theirs[k].time for k in both)
    out["both_solved"] = len(both)
    out["time_ratio"] = out["ours"]["median_time"] / out["roboplan"]["median_time"]
    return out


def print_table(s: dict) -> None:
    head = (
        f"{'planner':<10}{'problems':>9}{'solved':>8}{'valid':>7}{'plan+simp ms':>14}"
        f"{'plan ms':>9}{'length':>8}"
    )
    print(head)
    print("-" * len(head))
    for p in ("ours", "roboplan"):
        st = s[p]
        print(
            f"{p:<10}{st['problems']:>9}{st['solved']:>8}{st['valid']:>7}"
            f"{st['median_time'] * 1e3:>14.1f}{st['median_plan_time'] * 1e3:>9.1f}"
            f"{st['median_length']:>8.2f}"
        )
    print(
        f"median time ours / roboplan: {s['time_ratio']:.2f}; ours faster on "
        f"{s['faster']}/{s['both_solved']} problems both solved"
    )


if __name__ == "__main__":
    sys.exit(main())
