"""What separates a constrained problem's start and goal: the same problems planned again
with one obstacle removed at a time, and with the cone widened.

For the MBM upright problems of `bench_constrained.py` (the hand's axis within 2 degrees
of straight down). A problem that stays unsolved with the cone widened to 30 degrees but
solves at once with one obstacle removed names that obstacle, not the tolerance or a joint
limit, as what separates start and goal. This is evidence, not a proof: a plan that times
out proves nothing. Every solved path is re-checked by python-fcl at 0.005 rad in the world
it was planned in. `--extent-links` prints the vertical extent [m] of those links'
collision meshes at each goal (with the hand down, how tall a window the hand needs).

    python scripts/constrained_separators.py --family mbm_cage_upright --problems 5 \
        --without side_frontA side_frontB --cones 2 10 30 --json separators.json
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
sys.path.insert(0, os.path.dirname(__file__))

from bench_constrained import MBM_FAMILIES, hand_down, mbm_upright_problems  # noqa: E402

from planner.errors import PlannerError  # noqa: E402
from planner.planning import plan  # noqa: E402
from planner.planning.problem import Problem  # noqa: E402
from planner.planning.settings import PlanSettings  # noqa: E402
from planner.planning.verify import recheck_path  # noqa: E402


def variants(cones: list[float], without: list[str]) -> list[tuple[str, float, tuple[str, ...]]]:
    """(label, cone [deg], obstacles removed): each cone as it is, then each obstacle
    removed (and all of them) at the narrowest cone."""
    out = [(f"cone {c:g} deg", c, ()) for c in cones]
    narrow = min(cones)
    out += [(f"cone {narrow:g} deg, without {name}", narrow, (name,)) for name in without]
    if len(without) > 1:
        out.append((f"cone {narrow:g} deg, without all of them", narrow, tuple(without)))
    return out


def vertical_extent(robot, q: np.ndarray, links: list[str]) -> float:
    """max z - min z [m] of the collision mesh vertices of `links` at q."""
    gm = robot.collision_model
    data, gd = robot.model.createData(), pin.GeometryData(gm)
    pin.updateGeometryPlacements(robot.model, data, gm, gd, robot.space.q_pin(q))
    z = []
    for i, g in enumerate(gm.geometryObjects):
        if robot.model.frames[g.parentFrame].name not in links:
            continue
        M = gd.oMg[i]
        V = np.asarray(g.geometry.vertices())
        z.append((V @ M.rotation.T + M.translation)[:, 2])
    if not z:
        raise SystemExit(f"no collision geometry on links {links}")
    zz = np.concatenate(z)
    return float(zz.max() - zz.min())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mbm", default="../shared/mbm/panda", help="MBM Panda folder")
    ap.add_argument("--family", default="mbm_cage_upright", choices=sorted(MBM_FAMILIES))
    ap.add_argument("--problems", type=int, default=5, help="the family's first N problems")
    ap.add_argument("--without", nargs="*", default=[], help="obstacles to remove, one at a time")
    ap.add_argument("--cones", nargs="+", type=float, default=[2.0, 10.0, 30.0], help="[deg]")
    ap.add_argument("--time-limit", type=float, default=10.0, help="[s] per plan")
    ap.add_argument("--extent-links", nargs="*", default=[], help="links whose height to print")
    ap.add_argument("--json", metavar="OUT", help="write every run here")
    args = ap.parse_args()
    if not os.path.isdir(args.mbm):
        raise SystemExit(f"no MBM folder at {args.mbm}")

    problems = mbm_upright_problems(args.mbm, MBM_FAMILIES[args.family], args.problems)
    runs = []
    for k, p in enumerate(problems):
        names = {o.name for o in p.world.obstacles}
        unknown = [n for n in args.without if n not in names]
        if unknown:
            raise SystemExit(f"{p.name}: no obstacle {unknown[0]!r} (it has {sorted(names)})")
        if args.extent_links:
            h = vertical_extent(p.robot, p.goal.q, args.extent_links)
            print(f"{p.name}: {'+'.join(args.extent_links)} {h:.3f} m tall at the goal")
        for label, cone, drop in variants(args.cones, args.without):
            world = p.world
            for name in drop:
                world = world.without(name)
            axis = hand_down(p.robot, np.deg2rad(cone))
            problem = Problem(p.robot, world, p.start, p.goal, name=p.name, constraints=(axis,))
            t = time.perf_counter()
            try:
                r = plan(problem, PlanSettings(seed=k, time_limit=args.time_limit))
                solved, error = r.solved, "" if r.solved else r.message
            except PlannerError as e:  # recorded; the run goes on
                r, solved, error = None, False, str(e)
            wall = time.perf_counter() - t
            clean = bool(solved and recheck_path(p.robot, world, r.path, step=0.005).valid)
            run = dict(problem=p.name, variant=label, solved=solved, clean=clean, time=wall)
            runs.append(dict(run, error=error))
            print(f"{p.name}  {label:<45} {'solved' if solved else 'unsolved':<9} {wall:6.2f} s")
    print(f"\n{'variant':<45} solved  re-checked  median s")
    for label, _, _ in variants(args.cones, args.without):
        rs = [r for r in runs if r["variant"] == label]
        med = float(np.median([r["time"] for r in rs])) if rs else float("nan")
        print(
            f"{label:<45} {sum(r['solved'] for r in rs):>2}/{len(rs):<4}"
            f"{sum(r['clean'] for r in rs):>6}      {med:7.2f}"
        )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(runs, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
