"""Benchmark world variants on the MBM Panda problems: primitives, point cloud, held box.

Each problem is planned up to four ways in the same run, one after the other:

- `primitives`: the problem as MBM gives it;
- `pointcloud`: the scene's obstacles replaced by one octree obstacle, voxelised from
  points sampled on their surfaces; every path is re-checked against the ORIGINAL
  primitives (python-fcl, 0.005 rad steps), and a path that fails is re-checked against
  the cloud too, to tell a voxelisation gap from a planner fault;
- `attached`: the primitives world with a 4 x 4 x 12 cm box held in the hand; a start or
  goal in collision with the box is an `invalid input` (a skip, not a failure), and every
  path is re-checked with the box (the checker of the derived robot);
- `attached_place`: as `attached`, without the object the goal grasps. Every MBM goal is a
  grasp: the target object (a can, a cube) sits between the fingers, where the held box
  is, so `attached` finds every goal in collision. Here the box takes the target's place,
  as MoveIt removes an object from the world when it attaches it: the obstacle whose
  centre is nearest the box's centre at the goal is removed (and the allowed pairs that
  name it); a start or goal still in collision is an `invalid input`. The path is
  re-checked with the box against that world.

The held box (`--box-axis`, default x). Its centre is at the Panda TCP (z = 0.1034 m in
`panda_hand`); its 4 cm width lies along hand y, the axis the fingers close along, so
the finger pads would grip its two 4 x 12 cm faces. Its long axis lies along hand x,
across the gripper, as the MBM goals hold their cans (the can's axis is along hand x in
the bookshelf and table families): along hand z (`--box-axis z`) the box would reach
2.3 cm into the palm (the hand's mesh ends at z = 0.066 m) and 5 cm past the fingertips
(z = 0.112 m), which no grasp does. MBM's model holds the fingers at
0.065 m each (13 cm between pads, more than the Panda's 8 cm): the box does not touch
them here, so the touch links only matter for a closed gripper.

    python scripts/bench_world.py --mbm ../shared/mbm/panda --per-scene 10 --json out.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shlex
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from planner.collision import make_checker  # noqa: E402
from planner.collision.attached import attach  # noqa: E402
from planner.errors import StateInCollision  # noqa: E402
from planner.io.mbm import MbmSuite  # noqa: E402
from planner.kinematics.kinematics import Kinematics  # noqa: E402
from planner.model.robot import Robot  # noqa: E402
from planner.planning import plan  # noqa: E402
from planner.planning.problem import Problem  # noqa: E402
from planner.planning.settings import MotionCheckSettings, PlanSettings  # noqa: E402
from planner.planning.verify import recheck_path  # noqa: E402
from planner.world import (  # noqa: E402
    AttachedBody,
    Box,
    Obstacle,
    World,
    octree_from_points,
    surface_points,
)

TCP_Z = 0.1034  # [m] Panda TCP along panda_hand z
BOX_SIZE = (0.04, 0.04, 0.12)  # [m] full sides; the long side is the box's own z
CLOUD = "cloud"  # name of the point-cloud obstacle

# long axis of the held box in panda_hand -> R_hand_box (the box's z onto that axis)
BOX_AXES: dict[str, np.ndarray] = {
    "x": np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),  # +90 deg about y
    "z": np.eye(3),
}


def T_hand_box(axis: str) -> np.ndarray:
    """(4, 4) pose of the held box in panda_hand: centre at the TCP, long side on `axis`."""
    T = np.eye(4)
    T[:3, :3] = BOX_AXES[axis]
    T[:3, 3] = (0.0, 0.0, TCP_Z)
    return T


@dataclass(frozen=True)
class Prepared:
    """A variant of one problem: what to plan, and the robot and world to verify against."""

    problem: Problem
    check_robot: Robot
    check_world: World
    points: int = 0  # surface samples of the point cloud
    voxels: int = 0  # occupied voxels of the point cloud
    dropped_allowed: int = 0  # allowed pairs that named a replaced obstacle
    removed: str = ""  # obstacle taken out of the world (attached_place)


@dataclass
class Row:
    """One variant of one problem, as planned and re-checked."""

    variant: str
    scene: str
    index: int
    solved: bool = False
    verified: bool = False
    invalid_input: bool = False
    planning_time: float = np.nan  # [s]
    wall_time: float = np.nan  # [s] variant build + checker build + plan
    verify_time: float = np.nan  # [s]
    cloud_valid: bool | None = None  # pointcloud paths failing verification: clear of the cloud?
    points: int = 0
    voxels: int = 0
    removed: str = ""  # obstacle taken out of the world (attached_place)
    error: str = ""


@dataclass(frozen=True)
class Context:
    """What every variant shares: the options, the robot carrying the box, its kinematics."""

    args: argparse.Namespace
    attached_robot: Robot
    kinematics: Kinematics


def _primitives(problem: Problem, ctx: Context) -> Prepared:
    return Prepared(problem, problem.robot, problem.world)


def _pointcloud(problem: Problem, ctx: Context) -> Prepared:
    world = problem.world
    points = np.vstack([surface_points(o, ctx.args.spacing) for o in world.obstacles])
    octree = octree_from_points(points, ctx.args.resolution, f"{problem.name} surfaces")
    # allowed pairs that name a replaced obstacle no longer apply (the cloud is all of them)
    keep = set(problem.robot.link_names) | {CLOUD}
    allowed = frozenset(p for p in world.allowed if p <= keep)
    cloud_world = World((Obstacle(CLOUD, octree, np.eye(4)),), allowed)
    return Prepared(
        dataclasses.replace(problem, world=cloud_world),
        problem.robot,
        world,
        points=len(points),
        voxels=len(octree.centres),
        dropped_allowed=len(world.allowed) - len(allowed),
    )


def _attached(problem: Problem, ctx: Context) -> Prepared:
    robot = ctx.attached_robot
    return Prepared(dataclasses.replace(problem, robot=robot), robot, problem.world)


def _attached_place(problem: Problem, ctx: Context) -> Prepared:
    q_goal = problem.goal.q
    T_world_box = ctx.kinematics.frame_pose(q_goal, "panda_hand") @ T_hand_box(ctx.args.box_axis)
    world = problem.world
    target = min(
        world.obstacles, key=lambda o: float(np.linalg.norm(o.pose[:3, 3] - T_world_box[:3, 3]))
    )
    placed = World(
        tuple(o for o in world.obstacles if o is not target),
        frozenset(p for p in world.allowed if target.name not in p),
    )
    robot = ctx.attached_robot
    return Prepared(
        dataclasses.replace(problem, robot=robot, world=placed),
        robot,
        placed,
        dropped_allowed=len(world.allowed) - len(placed.allowed),
        removed=target.name,
    )


VARIANTS: dict[str, Callable[[Problem, Context], Prepared]] = {
    "primitives": _primitives,
    "pointcloud": _pointcloud,
    "attached": _attached,
    "attached_place": _attached_place,
}


def run_variant(
    name: str, problem: Problem, scene: str, index: int, ctx: Context, settings: PlanSettings
) -> Row:
    """Plan and re-check one variant of one problem; an exception is recorded, not raised."""
    args = ctx.args
    row = Row(name, scene, index)
    t0 = time.perf_counter()
    try:
        prep = VARIANTS[name](problem, ctx)
        row.points, row.voxels, row.removed = prep.points, prep.voxels, prep.removed
        try:
            res = plan(prep.problem, settings)
        except StateInCollision as e:  # the start or goal is not a valid input of this variant
            row.invalid_input, row.error = True, str(e)
            return row
        finally:
            row.wall_time = time.perf_counter() - t0
        row.solved, row.planning_time = res.solved, res.planning_time
        if res.solved:
            t1 = time.perf_counter()
            chk = make_checker(prep.check_robot, prep.check_world, "python-fcl")
            row.verified = recheck_path(
                prep.check_robot, prep.check_world, res.path, step=args.recheck_step, checker=chk
            ).valid
            if not row.verified and name == "pointcloud":
                row.cloud_valid = recheck_path(
                    prep.problem.robot, prep.problem.world, res.path, step=args.recheck_step
                ).valid
            row.verify_time = time.perf_counter() - t1
    except Exception as e:  # recorded, the benchmark goes on
        row.error = f"{type(e).__name__}: {e}"
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mbm", default="../shared/mbm/panda", help="MBM Panda folder")
    ap.add_argument("--per-scene", type=int, default=10, help="problems per scene family (max 100)")
    ap.add_argument("--scenes", nargs="*", default=None, help="scene families (default: all 7)")
    ap.add_argument(
        "--variants",
        nargs="*",
        default=list(VARIANTS),
        choices=list(VARIANTS),
        help="variants to plan (default: all)",
    )
    ap.add_argument("--planner", default="RRTConnect")
    ap.add_argument("--time-limit", type=float, default=10.0, help="[s] per problem and variant")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--resolution", type=float, default=0.01, help="[m] point-cloud voxel side")
    ap.add_argument("--spacing", type=float, default=0.01, help="[m] surface sample spacing")
    ap.add_argument(
        "--box-axis", default="x", choices=list(BOX_AXES), help="held box's long axis in the hand"
    )
    ap.add_argument(
        "--recheck-step", type=float, default=0.005, help="[rad] independent re-check step"
    )
    ap.add_argument("--json", default=None, help="write the summary here")
    ap.add_argument("--quiet", action="store_true", help="no per-problem lines on stderr")
    args = ap.parse_args()

    suite = MbmSuite(args.mbm)
    settings = PlanSettings(  # as bench_mbm.py's defaults
        planner=args.planner,
        time_limit=args.time_limit,
        seed=args.seed,
        simplify=True,
        motion=MotionCheckSettings(hierarchy=True, verify_step=0.002, certify=True),
    )
    body = AttachedBody(
        name="held_box",
        link="panda_hand",
        shape=Box(BOX_SIZE),
        pose=T_hand_box(args.box_axis),
        touch_links=("panda_leftfinger", "panda_rightfinger", "panda_hand"),
    )
    ctx = Context(args, attach(suite.robot, [body]), Kinematics(suite.robot))
    rows: list[Row] = []
    t_all = time.perf_counter()
    for scene in args.scenes or suite.scene_names():
        for index in suite.indices(scene)[: args.per_scene]:
            try:
                problem = suite.problem(scene, index)
            except Exception as e:  # recorded for every variant, the benchmark goes on
                err = f"{type(e).__name__}: {e}"
                rows += [Row(v, scene, index, error=err) for v in args.variants]
                continue
            for name in args.variants:
                row = run_variant(name, problem, scene, index, ctx, settings)
                rows.append(row)
                if not args.quiet:
                    print(_progress(row), file=sys.stderr, flush=True)
    wall = time.perf_counter() - t_all
    summary = summarise(rows, args, wall, settings)
    print_table(summary, args.variants)
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, "w") as f:
            json.dump(_json_ready(summary), f, indent=2)
    return 0


def _json_ready(x):
    """`x` with every NaN or infinity as None (strict JSON has neither)."""
    if isinstance(x, dict):
        return {k: _json_ready(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_json_ready(v) for v in x]
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


def _progress(r: Row) -> str:
    head = f"{r.variant:<10} {r.scene} {r.index:04d}"
    if r.invalid_input:
        return f"{head} INVALID INPUT {r.error}"
    if r.error:
        return f"{head} ERROR {r.error}"
    cloud = f" voxels={r.voxels}" if r.voxels else ""
    cloud += f" removed={r.removed}" if r.removed else ""
    extra = f" cloud_valid={r.cloud_valid}" if r.cloud_valid is not None else ""
    return (
        f"{head} solved={r.solved} verified={r.verified} t={r.planning_time * 1e3:.1f}ms "
        f"wall={r.wall_time:.2f}s{cloud}{extra}"
    )


def _stats(rows: list[Row]) -> dict:
    solved = [r for r in rows if r.solved]
    times = np.array([r.planning_time for r in solved]) if solved else np.array([np.nan])
    valid_inputs = sum(not r.invalid_input for r in rows)
    out = {
        "total": len(rows),
        "invalid_inputs": sum(r.invalid_input for r in rows),
        "valid_inputs": valid_inputs,
        "solved": len(solved),
        "solve_rate": len(solved) / valid_inputs if valid_inputs else float("nan"),
        "verified": sum(r.verified for r in rows),
        "verified_failures": sum(r.solved and not r.verified for r in rows),
        "errors": sum(bool(r.error) and not r.invalid_input for r in rows),
        "median_ms": float(np.median(times) * 1e3),
        "p95_ms": float(np.percentile(times, 95) * 1e3),
        "median_wall_s": float(np.median([r.wall_time for r in rows if r.solved] or [np.nan])),
    }
    voxels = [r.voxels for r in rows if r.voxels]
    if voxels:
        out["median_points"] = float(np.median([r.points for r in rows if r.voxels]))
        out["median_voxels"] = float(np.median(voxels))
    return out


def _paired(rows: list[Row], variant: str) -> dict | None:
    """Planning times of `variant` against primitives, on the problems both solved."""
    base = {(r.scene, r.index): r for r in rows if r.variant == "primitives" and r.solved}
    pairs = [
        (base[(r.scene, r.index)].planning_time, r.planning_time)
        for r in rows
        if r.variant == variant and r.solved and (r.scene, r.index) in base
    ]
    if not pairs:
        return None
    t_base, t_var = np.array(pairs).T
    return {
        "problems": len(pairs),
        "median_ms_primitives": float(np.median(t_base) * 1e3),
        "median_ms": float(np.median(t_var) * 1e3),
        "median_ratio": float(np.median(t_var / t_base)),
    }


def summarise(rows: list[Row], args, wall: float, settings: PlanSettings) -> dict:
    out: dict = {}
    for v in args.variants:
        vr = [r for r in rows if r.variant == v]
        st = _stats(vr)
        st["per_scene"] = {
            s: _stats([r for r in vr if r.scene == s]) for s in dict.fromkeys(r.scene for r in vr)
        }
        if v != "primitives" and "primitives" in args.variants:
            st["vs_primitives"] = _paired(rows, v)
        out[v] = st
    out["settings"] = {
        "mbm": os.path.abspath(args.mbm),
        "per_scene": args.per_scene,
        "scenes": args.scenes,
        "variants": args.variants,
        "planner": settings.planner,
        "time_limit": settings.time_limit,
        "seed": settings.seed,
        "simplify": settings.simplify,
        "hierarchy": settings.motion.hierarchy,
        "certify": settings.motion.certify,
        "verify_step": settings.motion.verify_step,
        "recheck_step": args.recheck_step,
        "cloud_resolution": args.resolution,
        "cloud_spacing": args.spacing,
        "box_size": list(BOX_SIZE),
        "box_axis": args.box_axis,
        "T_hand_box": T_hand_box(args.box_axis).tolist(),
    }
    out["command"] = shlex.join([sys.executable, *sys.argv])
    out["wall_time"] = wall
    out["problems"] = [dataclasses.asdict(r) for r in rows]
    return out


def print_table(s: dict, variants: list[str]) -> None:
    head = (
        f"{'variant':<16}{'scene':<24}{'solved':>9}{'invalid':>9}{'verified':>10}"
        f"{'median ms':>11}{'p95 ms':>10}"
    )
    print(head)
    print("-" * len(head))
    for v in variants:
        st = s[v]
        for name, sc in [*st["per_scene"].items(), ("ALL", st)]:
            print(
                f"{v:<16}{name:<24}{sc['solved']:>4}/{sc['valid_inputs']:<4}"
                f"{sc['invalid_inputs']:>9}{sc['verified']:>4}/{sc['solved']:<5}"
                f"{sc['median_ms']:>11.1f}{sc['p95_ms']:>10.1f}"
            )
        print("-" * len(head))
    for v in variants:
        st = s[v]
        line = (
            f"{v}: solved {st['solved']}/{st['valid_inputs']} valid inputs "
            f"({100 * st['solve_rate']:.1f} %), {st['invalid_inputs']} invalid, "
            f"{st['verified_failures']} verification failures, {st['errors']} errors"
        )
        if st.get("median_voxels"):
            line += f"; median cloud {st['median_points']:.0f} points, "
            line += f"{st['median_voxels']:.0f} voxels"
        pair = st.get("vs_primitives")
        if pair:
            line += (
                f"; on {pair['problems']} solved by both: median {pair['median_ms']:.1f} ms vs "
                f"{pair['median_ms_primitives']:.1f} ms (median ratio {pair['median_ratio']:.2f})"
            )
        print(line)


if __name__ == "__main__":
    raise SystemExit(main())
