"""Cartesian benchmark: straight 20 cm moves of the Panda hand from MBM start states.

For each MBM start (table_pick and box scenes by default) a few random directions are
tried whose end pose has a collision-free IK solution. Every result is re-checked
(python-fcl, 0.005 rad). A move that stops at a collision counts as blocked; its fraction
is right if the part achieved is clean and the line 2 mm further is not. Prints a table
(`--json OUT` writes it with every move).

    python scripts/bench_cartesian.py --mbm ../shared/mbm/panda --per-scene 10 --directions 4
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections import Counter

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from planner.collision import make_checker  # noqa: E402
from planner.io.mbm import MbmSuite  # noqa: E402
from planner.kinematics.ik import IkSettings, IkSolver  # noqa: E402
from planner.kinematics.kinematics import Kinematics  # noqa: E402
from planner.planning import recheck_path  # noqa: E402
from planner.trajectory.cartesian import CartesianStop, plan_cartesian  # noqa: E402


def targets(robot, checker, q0, frame, rng, count, length, *, blocked=False):
    """`count` end poses `length` away in random directions, reachable by IK from q0.

    Their IK solution is collision-free (free directions), or with `blocked` in collision
    (the line must stop before its end).
    """
    solver = IkSolver(robot, frame, IkSettings(restarts=False))
    T0 = Kinematics(robot).frame_pose(q0, frame)
    out, tries = [], 0
    while len(out) < count and tries < 100 * count:
        tries += 1
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        T = T0.copy()
        T[:3, 3] += length * d
        end = solver.solve(T, q0)
        if end.solved and checker.is_valid(end.q) != blocked:
            out.append((T0, T, d))
    return out


def blocked_right(robot, world, frame, res, T0, d, length) -> bool:
    """The part achieved is clean and 2 mm further along the line collides."""
    if not recheck_path(robot, world, res.path, step=0.005).valid:
        return False
    T = T0.copy()
    T[:3, 3] += (length * res.fraction + 0.002) * d
    sol = IkSolver(robot, frame, IkSettings(restarts=False)).solve(T, res.path[-1])
    if not sol.solved:
        return False
    return not recheck_path(robot, world, np.vstack([res.path[-1], sol.q]), step=0.005).valid


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mbm", default="../shared/mbm/panda", help="MBM Panda folder")
    ap.add_argument("--scenes", nargs="*", default=["table_pick_panda", "box_panda"])
    ap.add_argument("--per-scene", type=int, default=10, help="start states per scene")
    ap.add_argument("--directions", type=int, default=4, help="free moves per start state")
    ap.add_argument("--blocked", type=int, default=1, help="blocked moves per start state")
    ap.add_argument("--length", type=float, default=0.2, help="[m] of each move")
    ap.add_argument("--frame", default="panda_hand")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None, help="write the table and the moves here")
    args = ap.parse_args()
    suite = MbmSuite(args.mbm)
    rng = np.random.default_rng(args.seed)
    moves = []
    for scene in args.scenes:
        for index in suite.indices(scene)[: args.per_scene]:
            problem = suite.problem(scene, index)
            robot, world = problem.robot, problem.world
            checker = make_checker(robot, world)
            q0 = problem.start
            free = targets(robot, checker, q0, args.frame, rng, args.directions, args.length)
            hit = targets(
                robot, checker, q0, args.frame, rng, args.blocked, args.length, blocked=True
            )
            for kind, (T0, T, d) in [("free", m) for m in free] + [("blocked", m) for m in hit]:
                res = plan_cartesian(robot, world, q0, args.frame, [T], checker=checker)
                row = {
                    "scene": scene,
                    "index": index,
                    "kind": kind,
                    "direction": d.tolist(),
                    "stop": res.stop.value,
                    "fraction": res.fraction,
                    "line_deviation": res.max_line_deviation,
                    "orientation_deviation": res.max_orientation_deviation,
                    "ms": res.planning_time * 1e3,
                    "clean": bool(recheck_path(robot, world, res.path, step=0.005).valid),
                }
                if res.stop is CartesianStop.COLLISION:
                    row["fraction_right"] = blocked_right(
                        robot, world, args.frame, res, T0, d, args.length
                    )
                moves.append(row)
                print(
                    f"{scene} {index:04d} {row['stop']:<11} fraction={res.fraction:.4f} "
                    f"line={res.max_line_deviation * 1e3:.4f}mm "
                    f"rot={res.max_orientation_deviation:.2e} clean={row['clean']} "
                    f"{row.get('fraction_right', '')}",
                    flush=True,
                )
    summary = summarise(moves)
    print_table(summary)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"summary": summary, "moves": moves}, f, indent=2)
    return 0


def summarise(moves: list[dict]) -> dict:
    free = [m for m in moves if m["kind"] == "free"]
    complete = [m for m in free if m["stop"] == "complete"]
    blocked = [m for m in moves if m["stop"] == "collision"]
    return {
        "moves": len(moves),
        "free_moves": len(free),
        "blocked_moves": sum(m["kind"] == "blocked" for m in moves),
        "stops": {
            k: dict(Counter(m["stop"] for m in moves if m["kind"] == k))
            for k in ("free", "blocked")
        },  # fmt: skip
        "complete": len(complete),
        "complete_within_bars": sum(
            m["fraction"] == 1.0
            and m["line_deviation"] <= 1e-3
            and m["orientation_deviation"] <= 0.01
            for m in complete
        ),
        "max_line_deviation_mm": 1e3 * max((m["line_deviation"] for m in complete), default=0.0),
        "max_orientation_deviation": max(
            (m["orientation_deviation"] for m in complete), default=0.0
        ),
        "clean": sum(m["clean"] for m in moves),
        "blocked": len(blocked),
        "blocked_fraction_right": sum(m.get("fraction_right", False) for m in blocked),
        "median_ms": float(np.median([m["ms"] for m in moves])) if moves else float("nan"),
    }


def print_table(s: dict) -> None:
    print(
        f"free moves {s['free_moves']}: complete {s['complete']} (within 1 mm / 0.01 rad: "
        f"{s['complete_within_bars']}; max {s['max_line_deviation_mm']:.4f} mm, "
        f"{s['max_orientation_deviation']:.2e} rad); moves stopped by a collision "
        f"{s['blocked']} of {s['blocked_moves']} aimed into one (fraction right: "
        f"{s['blocked_fraction_right']}), stops {s['stops']}, re-check clean {s['clean']}, "
        f"median {s['median_ms']:.1f} ms"
    )


if __name__ == "__main__":
    raise SystemExit(main())
