"""Robots side by side on the same kinds of scenes: shelf, table and cage, planning times.

Each scene is built in front of the robot's base from fixed proportions (a shelf of three
boards, a table with three boxes on it, a cage open at the front between two bars); its
obstacles shift with the seed. A problem's start and goal are random configurations whose
flange lies in the scene's start and goal regions (in front of one shelf board and the
next, the table's left and right, in front of the cage and inside it), collision-free;
every robot plans every seed of every scene in turn, interleaved, with `plan()`'s defaults.
Every returned path is re-checked by python-fcl at 0.005 rad. Prints per robot and scene
the solved count and the median and p95 planning time, and each robot's median over all
its problems against the first robot's; `--json OUT` writes the table and every run.

    python scripts/bench_robots.py --robots panda ur5 \
        /tmp/ur5_robotiq/ur5_robotiq.urdf:/tmp/ur5_robotiq/ur5_robotiq.srdf --seeds 10

A URDF path is a robot too, and URDF:SRDF with its SRDF (`scripts/make_ur5_robotiq.py`
writes the UR5 with a Robotiq 2F-85 gripper, and the UR5's SRDF next to it); `--flange
NAME` per robot sets the frame the regions hold (default: the last joint's frame).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from planner.collision import make_checker  # noqa: E402
from planner.kinematics.kinematics import Kinematics  # noqa: E402
from planner.model.robot import Robot  # noqa: E402
from planner.planning import plan  # noqa: E402
from planner.planning.problem import Problem  # noqa: E402
from planner.planning.settings import PlanSettings  # noqa: E402
from planner.planning.verify import recheck_path  # noqa: E402
from planner.world.shapes import Box  # noqa: E402
from planner.world.world import Obstacle, World  # noqa: E402

SCENES = ("shelf", "table", "cage")
Region = tuple[tuple[float, float, float], tuple[float, float, float]]  # (low, high) [m]


def _box(name: str, size, centre) -> Obstacle:
    pose = np.eye(4)
    pose[:3, 3] = centre
    return Obstacle(name, Box(tuple(float(s) for s in size)), pose)


def scene(kind: str, rng: np.random.Generator) -> tuple[World, Region, Region]:
    """The obstacles of one scene and its start and goal regions of the flange."""
    dx, dy = rng.uniform(-0.03, 0.03, 2)  # the seed's shift
    if kind == "shelf":  # three boards 0.3 m apart, 0.65 m in front of the base
        x0, w = 0.65 + dx, 0.8
        obs = [_box(f"board{k}", (0.3, w, 0.02), (x0 + 0.15, dy, 0.3 * k)) for k in range(3)]
        obs += [
            _box("back", (0.02, w, 0.62), (x0 + 0.3, dy, 0.3)),
            _box("left", (0.3, 0.02, 0.62), (x0 + 0.15, dy + w / 2, 0.3)),
            _box("right", (0.3, 0.02, 0.62), (x0 + 0.15, dy - w / 2, 0.3)),
        ]
        lo, hi = (x0 - 0.12, dy - 0.25, 0.06), (x0 + 0.02, dy + 0.25, 0.24)
        return World(tuple(obs)), (lo, hi), ((lo[0], lo[1], 0.36), (hi[0], hi[1], 0.54))
    if kind == "table":  # a table top at the base's height with three boxes on it
        obs = [_box("table", (0.7, 1.2, 0.04), (0.6 + dx, dy, -0.02))]
        for k in range(3):
            x, y = rng.uniform(0.4, 0.75), rng.uniform(-0.35, 0.35)
            obs.append(_box(f"box{k}", (0.07, 0.07, 0.18), (x + dx, y + dy, 0.09)))
        start = ((0.35, 0.25, 0.25), (0.6, 0.45, 0.45))
        goal = ((0.35, -0.45, 0.25), (0.6, -0.25, 0.45))
        return World(tuple(obs)), start, goal
    if kind == "cage":  # walls, a cap and a floor; the front open between two bars
        x0, w, h = 0.45 + dx, 0.6, 0.8
        obs = [
            _box("floor", (0.5, w, 0.04), (x0 + 0.25, dy, -0.02)),
            _box("cap", (0.5, w, 0.04), (x0 + 0.25, dy, h)),
            _box("back", (0.04, w, h), (x0 + 0.5, dy, h / 2)),
            _box("left", (0.5, 0.04, h), (x0 + 0.25, dy + w / 2, h / 2)),
            _box("right", (0.5, 0.04, h), (x0 + 0.25, dy - w / 2, h / 2)),
            _box("bar_low", (0.04, w, 0.04), (x0, dy, 0.25)),
            _box("bar_high", (0.04, w, 0.04), (x0, dy, 0.55)),
        ]
        start = ((x0 - 0.3, dy - 0.2, 0.3), (x0 - 0.12, dy + 0.2, 0.6))
        goal = ((x0 + 0.12, dy - 0.15, 0.32), (x0 + 0.3, dy + 0.15, 0.48))
        return World(tuple(obs)), start, goal
    raise SystemExit(f"unknown scene {kind!r} (known: {', '.join(SCENES)})")


def sample_in(robot: Robot, kin: Kinematics, frame: int, region: Region, checker, rng, tries: int):
    """A valid configuration whose `frame` lies in `region`, or None after `tries` draws."""
    lo, hi = np.array(region[0]), np.array(region[1])
    for _ in range(tries):
        q = robot.space.random_configuration(rng)
        p = kin.frame_pose(q, frame)[:3, 3]
        if np.all(p >= lo) and np.all(p <= hi) and checker.is_valid(q):
            return q
    return None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", nargs="+", default=["panda"], help="names or URDF paths")
    ap.add_argument("--flange", nargs="*", default=[], help="per robot: the regions' frame")
    ap.add_argument("--scenes", nargs="*", default=list(SCENES), choices=SCENES)
    ap.add_argument("--seeds", type=int, default=10, help="problems 0 .. N-1 per scene")
    ap.add_argument("--time-limit", type=float, default=10.0, help="[s] per plan")
    ap.add_argument("--tries", type=int, default=200_000, help="draws per start or goal")
    ap.add_argument("--json", metavar="OUT", help="write the table and every run here")
    args = ap.parse_args()

    robots = [_robot(r) for r in args.robots]
    labels = [_label(r) for r in args.robots]
    kins = [Kinematics(r) for r in robots]
    flanges = [
        r.frame_id(args.flange[i]) if i < len(args.flange) else _last_joint_frame(r)
        for i, r in enumerate(robots)
    ]
    runs: list[dict] = []
    for kind in args.scenes:
        for seed in range(args.seeds):
            for label, robot, kin, flange in zip(labels, robots, kins, flanges, strict=True):
                rng = np.random.default_rng([seed, SCENES.index(kind)])
                world, start_region, goal_region = scene(kind, rng)
                checker = make_checker(robot, world)
                start = sample_in(robot, kin, flange, start_region, checker, rng, args.tries)
                goal = sample_in(robot, kin, flange, goal_region, checker, rng, args.tries)
                run = dict(robot=label, scene=kind, seed=seed, solved=False, valid=False)
                if start is None or goal is None:
                    runs.append(dict(run, error="no start or goal in the regions"))
                    print(f"{label:<20} {kind:<6} {seed:3d}  no start or goal", flush=True)
                    continue
                problem = Problem(robot, world, start, goal, name=f"{kind}/{seed}")
                t0 = time.perf_counter()
                r = plan(problem, PlanSettings(seed=seed, time_limit=args.time_limit))
                wall = time.perf_counter() - t0
                valid = r.solved and recheck_path(robot, world, r.path, step=0.005).valid
                run.update(solved=r.solved, valid=valid, planning_time=r.planning_time, wall=wall)
                runs.append(run)
                print(
                    f"{label:<20} {kind:<6} {seed:3d}  {'solved' if r.solved else 'unsolved'}"
                    f"  valid={valid}  {r.planning_time * 1e3:8.1f} ms",
                    flush=True,
                )
    table = _table(runs, labels, args.scenes)
    _print(table)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"table": table, "runs": runs}, f, indent=1)
    return 0


def _robot(spec: str) -> Robot:
    """A robot by example-robot-data name, URDF path, or URDF:SRDF paths."""
    urdf, _, srdf = spec.partition(":")
    if urdf.endswith(".urdf"):
        return Robot(urdf, srdf or None)
    return Robot.from_name(spec)


def _label(spec: str) -> str:
    urdf, _, srdf = spec.partition(":")
    name = os.path.basename(urdf).removesuffix(".urdf")
    return name + ("+srdf" if srdf else "")


def _last_joint_frame(robot: Robot) -> int:
    """The frame of the robot's last moving joint (its flange, on a serial arm)."""
    name = robot.model.names[robot.model.njoints - 1]
    return robot.model.getFrameId(name)


def _table(runs: list[dict], labels: list[str], scenes: list[str]) -> list[dict]:
    """Per robot and scene (and "all"): solved, valid, median and p95 planning time,
    and the median's ratio to the first robot's."""
    rows = []
    for kind in [*scenes, "all"]:
        ref = None
        for label in labels:
            rs = [r for r in runs if r["robot"] == label and kind in ("all", r["scene"])]
            times = [r["planning_time"] for r in rs if r["solved"]]
            med = float(np.median(times)) if times else float("nan")
            ref = med if ref is None else ref
            rows.append(
                dict(
                    robot=label,
                    scene=kind,
                    problems=sum("error" not in r for r in rs),
                    solved=sum(r["solved"] for r in rs),
                    valid=sum(r["valid"] for r in rs),
                    median_planning_time=med,
                    p95_planning_time=float(np.percentile(times, 95)) if times else float("nan"),
                    median_over_first=med / ref if ref else float("nan"),
                )
            )
    return rows


def _print(table: list[dict]) -> None:
    head = f"{'robot':<22}{'scene':<7}{'solved':>8}{'valid':>7}{'median ms':>11}{'p95 ms':>9}"
    print(f"\n{head}  x first")
    for t in table:
        print(
            f"{t['robot']:<22}{t['scene']:<7}{t['solved']:>4}/{t['problems']:<3}{t['valid']:>7}"
            f"{t['median_planning_time'] * 1e3:>11.1f}{t['p95_planning_time'] * 1e3:>9.1f}"
            f"  {t['median_over_first']:.2f}"
        )


if __name__ == "__main__":
    sys.exit(main())
