"""Collision checking cost: the exact coal check against the sphere hierarchy in front of it.

Per robot (MBM Panda, MBM Fetch, the 14-joint Baxter of `scenes/baxter_shelf.yaml`) and
scene, the states and motions come from a real planning run (RRT-Connect, recorded as
the planner asks for them), so they have the distribution planning sees. For each:

- microseconds per state check: the exact check (`CoalChecker.is_valid`: hulls, then
  meshes) and the hierarchy (`HierarchicalChecker`, one call per state), and the share of
  states each level decides (outer spheres: free; inner spheres: colliding; the rest go
  to the exact check);
- microseconds per motion check at the planning step, on the motions the planner asked
  about: discrete checks in bisection order with the exact check; the same states in
  one batched kernel call (what planning uses: undecided states go to the exact check);
  and the hierarchy's certified kernel (sphere distance bounds certify clear
  stretches, as the final certification does).

Every verdict of the hierarchy (states, batched motions) is compared with the exact
check's (a mismatch is an error). The certified kernel at the planning step is another
discretisation of the same motion (intervals stop splitting at the step, not at fixed
states), so its answers may differ from the discrete check's where a collision lies
between the states one of them looks at; those are counted apart (`coarse_differences`),
not as errors. Prints a table; `--json OUT` writes it.

    python scripts/bench_checker.py --json checker.json
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings
from dataclasses import asdict, dataclass

import numpy as np

from planner.collision import CertificateRule, CoalChecker, HierarchicalChecker, kernels
from planner.io.mbm import MbmSuite
from planner.io.scene import load_scene
from planner.model.reach import point_speed_bounds
from planner.planning import MotionCheckSettings, PlanSettings, Problem, plan
from planner.planning.motion import CertifiedSegmentValidator, SegmentValidator
from planner.planning.planners import RRTConnectSettings

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


@dataclass
class Row:
    robot: str
    scene: str
    dof: int
    pairs: int
    states: int
    exact_us_per_state: float
    hierarchy_us_per_state: float
    free_by_spheres: float  # share of states
    colliding_by_spheres: float
    to_exact: float
    motions: int
    exact_us_per_motion: float
    batched_us_per_motion: float
    certified_us_per_motion: float
    mismatches: int
    coarse_differences: int = 0  # certified at the planning step vs discrete at it
    # the states the spheres leave open: the whole exact check against the exact check of
    # only the pairs they leave open (`CoalChecker.pairs_valid`), and how many those are
    undecided_whole_us: float = 0.0
    undecided_open_us: float = 0.0
    open_pairs: float = 0.0


class _Recorder(HierarchicalChecker):
    """Records the states and motions the planner asks about."""

    def __init__(self, *args, **kwargs):
        self.states: list[np.ndarray] = []
        self.motions: list[tuple[np.ndarray, np.ndarray]] = []
        self.recording = False  # not the checker's own warm-up
        super().__init__(*args, **kwargs)
        self.recording = True

    def is_valid(self, q):
        if self.recording:
            self.states.append(np.array(q))
        return super().is_valid(q)

    def motion_states_valid(self, qa, d, ts):
        if self.recording:  # the planner's batched discrete motion checks
            self.motions.append((np.array(qa), np.array(qa) + np.array(d)))
        return super().motion_states_valid(qa, d, ts)


def _time(fn, items, reps: int = 3) -> float:
    """Best-of-reps mean time per item [us]."""
    best = np.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        for it in items:
            fn(it)
        best = min(best, (time.perf_counter() - t0) / max(len(items), 1))
    return best * 1e6


def measure(robot_name: str, scene: str, problem: Problem, limit: int) -> Row:
    rec = _Recorder(problem.robot, problem.world)
    # OMPL's RRT-Connect: its queries come through Python, where they are recorded
    plan(
        problem,
        PlanSettings(
            seed=0,
            simplify=False,
            time_limit=10,
            planner_settings=RRTConnectSettings(compiled=False),
        ),
        checker=rec,
    )
    rng = np.random.default_rng(0)
    states = [rec.states[i] for i in rng.permutation(len(rec.states))[:limit]]
    motions = [rec.motions[i] for i in rng.permutation(len(rec.motions))[:limit]]
    exact = CoalChecker(problem.robot, problem.world)
    hier = HierarchicalChecker(problem.robot, problem.world)
    verdicts = np.array([hier.decide_states(q[None])[0] for q in states])
    truth = np.array([exact.is_valid(q) for q in states])
    mismatches = int(((verdicts == kernels.FREE) & ~truth).sum())
    mismatches += int(((verdicts == kernels.COLLIDES) & truth).sum())
    step = MotionCheckSettings().resolved_planning_step(problem)
    discrete = SegmentValidator(
        problem.robot, exact.is_valid, step, speed_bounds=point_speed_bounds(problem.robot)
    )
    batched = SegmentValidator(
        problem.robot, hier.is_valid, step, states_valid=hier.motion_states_valid
    )
    certified = CertifiedSegmentValidator(problem.robot, hier, CertificateRule(step))
    undecided = [
        (q, hier.open_pairs(q)[1])
        for q, v in zip(states, verdicts, strict=True)
        if v == kernels.UNDECIDED
    ]
    mismatches += sum(exact.is_valid(q) != exact.pairs_valid(q, p) for q, p in undecided)
    coarse = 0
    for qa, qb in motions[:50]:
        truth = discrete.check(qa, qb)
        mismatches += batched.check(qa, qb) != truth
        coarse += certified.check(qa, qb) != truth
    n = max(len(states), 1)
    return Row(
        robot=robot_name,
        scene=scene,
        dof=problem.robot.dof,
        pairs=len(hier.pairs),
        states=len(states),
        exact_us_per_state=_time(exact.is_valid, states),
        hierarchy_us_per_state=_time(hier.is_valid, states),
        free_by_spheres=float((verdicts == kernels.FREE).sum() / n),
        colliding_by_spheres=float((verdicts == kernels.COLLIDES).sum() / n),
        to_exact=float((verdicts == kernels.UNDECIDED).sum() / n),
        motions=len(motions),
        exact_us_per_motion=_time(lambda m: discrete.check(*m), motions, reps=1),
        batched_us_per_motion=_time(lambda m: batched.check(*m), motions, reps=1),
        certified_us_per_motion=_time(lambda m: certified.check(*m), motions, reps=1),
        mismatches=int(mismatches),
        coarse_differences=int(coarse),
        undecided_whole_us=_time(lambda u: exact.is_valid(u[0]), undecided),
        undecided_open_us=_time(lambda u: exact.pairs_valid(*u), undecided),
        open_pairs=float(np.mean([len(p) for _, p in undecided])) if undecided else 0.0,
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--panda", default=os.path.join(ROOT, "..", "shared", "mbm", "panda"))
    ap.add_argument("--fetch", default=os.path.join(ROOT, "..", "shared", "mbm", "fetch"))
    ap.add_argument("--baxter", default=os.path.join(ROOT, "scenes", "baxter_shelf.yaml"))
    ap.add_argument("--per-scene", type=int, default=1, help="MBM problems per scene family")
    ap.add_argument("--states", type=int, default=2000, help="states and motions timed per scene")
    ap.add_argument("--json", default=None, metavar="OUT")
    args = ap.parse_args()
    warnings.simplefilter("ignore")  # MBM Fetch's unknown joints and clamped limits
    rows: list[Row] = []
    for name, folder in (("panda", args.panda), ("fetch", args.fetch)):
        if not os.path.isdir(folder):
            print(f"skipping {name}: {folder} not found")
            continue
        suite = MbmSuite(folder)
        for family in suite.scene_names():
            for index in suite.indices(family)[: args.per_scene]:
                p = suite.problem(family, index)
                rows.append(measure(name, f"{family}/{index:04d}", p, args.states))
                _print_row(rows[-1], header=len(rows) == 1)
    spec = load_scene(args.baxter)
    rows.append(measure("baxter (14 dof)", spec.name, spec.problem, args.states))
    _print_row(rows[-1], header=len(rows) == 1)
    _print_summary(rows)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump([asdict(r) for r in rows], f, indent=1)
            f.write("\n")
    return 1 if any(r.mismatches for r in rows) else 0


def _print_row(r: Row, *, header: bool) -> None:
    if header:
        print(
            f"{'robot':16s}{'scene':32s}{'pairs':>6s}{'exact us':>10s}{'hier us':>9s}"
            f"{'free%':>7s}{'coll%':>7s}{'exact%':>7s}{'exact us/mot':>13s}{'batch us/mot':>13s}"
            f"{'cert us/mot':>12s}{'bad':>5s}{'coarse':>7s}{'open':>6s}{'whole us':>9s}"
            f"{'open us':>8s}"
        )
    print(
        f"{r.robot:16s}{r.scene:32s}{r.pairs:>6d}{r.exact_us_per_state:>10.1f}"
        f"{r.hierarchy_us_per_state:>9.1f}{100 * r.free_by_spheres:>7.0f}"
        f"{100 * r.colliding_by_spheres:>7.0f}{100 * r.to_exact:>7.0f}"
        f"{r.exact_us_per_motion:>13.0f}{r.batched_us_per_motion:>13.0f}"
        f"{r.certified_us_per_motion:>12.0f}{r.mismatches:>5d}{r.coarse_differences:>7d}"
        f"{r.open_pairs:>6.1f}{r.undecided_whole_us:>9.1f}{r.undecided_open_us:>8.1f}",
        flush=True,
    )


def _print_summary(rows: list[Row]) -> None:
    print()
    print(
        f"{'robot':16s}{'exact us/state':>15s}{'hier us/state':>14s}"
        f"{'exact us/motion':>16s}{'batched us/motion':>18s}{'certified us/motion':>20s}"
        f"{'undecided: whole us':>20s}{'open pairs us':>14s}"
    )
    for robot in dict.fromkeys(r.robot for r in rows):
        rs = [r for r in rows if r.robot == robot]

        def med(k: str, rs: list[Row] = rs) -> float:
            return float(np.median([getattr(r, k) for r in rs]))

        print(
            f"{robot:16s}{med('exact_us_per_state'):>15.1f}{med('hierarchy_us_per_state'):>14.1f}"
            f"{med('exact_us_per_motion'):>16.0f}{med('batched_us_per_motion'):>18.0f}"
            f"{med('certified_us_per_motion'):>20.0f}"
            f"{med('undecided_whole_us'):>20.1f}{med('undecided_open_us'):>14.1f}"
        )


if __name__ == "__main__":
    raise SystemExit(main())
