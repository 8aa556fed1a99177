"""Adversarial audit of motion certificates against a dense exact check.

Motions built to be hard for a certificate, on Panda, Fetch and Baxter scenes:

- `graze`: through a state just past a contact (1e-5 to 3e-3 m deep along the approach),
  in a random direction: the motion collides along a short stretch, or just misses;
- `near`: through a state 2e-5 to 1e-3 m short of a contact, tangent to the contact
  (orthogonal to the pair distance's gradient): free motions within a millimetre;
- `plate`: across a thin plate (1-5 mm) placed through a robot body.

Contacts come from random free states and directions, bisected to the first collision
(about a quarter in the scene without obstacles: self contacts). Each motion is
certified (`certify_motion` with the default `CertificateRule`) by the sphere hierarchy
(`HierarchicalChecker`) and by coal alone (`CoalChecker`), and compared with a dense
exact check: every state at most `--step` (2e-4 rad) apart on every joint, exact meshes
(coal; a share `--fcl-share` of the motions, every disagreement and every colliding
stretch a certificate passed are re-checked by python-fcl, an independent narrow phase).

Wrong verdicts are counted both ways. "Certified but collides" is a failure where the
colliding stretch (bisected to 1e-9 of the motion) moves the colliding pair by more than
the certificate's tolerance (pair motion bound `W[k] @ |dq|`, `planner.model.reach`);
shorter stretches are what the certificate's tolerance allows. "Collides but free" is a
certificate collision state that python-fcl and the dense check both find free.

    python scripts/audit_certificates.py --json audit.json         # 3 x 3400 motions
    python scripts/audit_certificates.py --n 60                    # a small run
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from dataclasses import asdict, dataclass, field

import numpy as np
import pinocchio as pin

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from planner.collision import (  # noqa: E402
    CertificateRule,
    CoalChecker,
    FclChecker,
    HierarchicalChecker,
)
from planner.io.mbm import MbmSuite  # noqa: E402
from planner.io.scene import load_scene  # noqa: E402
from planner.model.robot import Robot  # noqa: E402
from planner.planning.settings import MotionCheckSettings  # noqa: E402
from planner.world.shapes import Box  # noqa: E402
from planner.world.world import Obstacle, World  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
KINDS = ("graze", "near", "plate")
NEAR = 1e-3  # [m] a free motion this close to contact is near-contact
CHECKERS = ("hierarchy", "coal")


@dataclass(frozen=True)
class Motion:
    """One adversarial segment qa -> qb, and how it was built."""

    kind: str
    qa: np.ndarray
    qb: np.ndarray
    self_pair: bool  # built at a contact of two robot bodies
    gap: float  # [m] signed distance aimed at (< 0: depth), plate thickness for plates


@dataclass(frozen=True)
class Truth:
    """The dense exact check of a motion: colliding stretches and how far they move a pair."""

    collides: bool
    states: int
    stretch_motion: float = 0.0  # [m] largest pair motion over one colliding stretch
    pair: tuple[str, str] | None = None


class Scene:
    """One world for one robot: its checkers, the exact pair distance, and contacts."""

    def __init__(self, name: str, robot: Robot, world: World, rng: np.random.Generator):
        self.name, self.robot, self.world, self.rng = name, robot, world, rng
        self.coal = CoalChecker(robot, world)
        self.hierarchy = HierarchicalChecker(robot, world)
        self._fcl: FclChecker | None = None
        self._data = robot.model.createData()
        self._gd = pin.GeometryData(self.coal.geometry_model)
        self._index = {}
        for k, p in enumerate(self.coal.pairs):
            self._index.setdefault(p.names, []).append(k)
        self.W = self.coal.motion_weights
        self.misses = {"no pair": 0, "slope": 0, "ends collide": 0}

    @property
    def fcl(self) -> FclChecker:
        if self._fcl is None:
            self._fcl = FclChecker(self.robot, self.world)
        return self._fcl

    def distance(self, q: np.ndarray, k: int) -> float:
        """The exact distance [m] of pair k at q (coal, negative when penetrating)."""
        gm = self.coal.geometry_model
        pin.updateGeometryPlacements(
            self.robot.model, self._data, gm, self._gd, self.robot.space.q_pin(q)
        )
        return float(pin.computeDistance(gm, self._gd, k).min_distance) - self.coal.padding[k]

    def free(self, q: np.ndarray) -> bool:
        """Within the limits and collision-free (the hierarchy: the exact check's answers)."""
        return self.robot.space.within_limits(q) and self.hierarchy.is_valid(q)

    def random_free(self, tries: int = 200) -> np.ndarray | None:
        for _ in range(tries):
            q = self.robot.space.random_configuration(self.rng)
            if self.free(q):
                return q
        return None

    def colliding_pair(self, q: np.ndarray) -> int | None:
        """Index of a pair colliding at q."""
        for names in self.coal.colliding_pairs(q):
            for k in self._index[names]:
                if not self.coal.pairs_valid(q, np.array([k])):
                    return k
        return None

    def contact(self):
        """(q, d, t, k, slope): pair k touches at q + t d, closing at `slope` [m per unit t]."""
        q = self.random_free()
        if q is None:
            return None
        for _ in range(50):  # towards a colliding state: the line stays within the limits
            q2 = self.robot.space.random_configuration(self.rng)
            if not self.hierarchy.is_valid(q2):
                break
        else:
            return None
        d = self.robot.space.difference(q, q2)
        span = float(np.abs(d).max())
        d /= span
        a, b = 0.0, 0.0
        while True:
            a, b = b, min(b + 0.01, span)
            if not self.hierarchy.is_valid(q + b * d):
                break
        k = self.colliding_pair(q + b * d)
        if k is None:
            self.misses["no pair"] += 1
            return None
        for _ in range(40):
            m = 0.5 * (a + b)
            a, b = (m, b) if self.coal.is_valid(q + m * d) else (a, m)
        h = 2e-3
        slope = self.distance(q + (a - h) * d, k) / h
        if not slope > 1e-3:
            self.misses["slope"] += 1
            return None
        return q, d, b, k, slope

    def gradient(self, q: np.ndarray, k: int) -> np.ndarray:
        h = 1e-5
        d0 = self.distance(q, k)
        g = np.zeros(self.robot.dof)
        for j in range(self.robot.dof):
            e = np.zeros(self.robot.dof)
            e[j] = h
            g[j] = (self.distance(q + e, k) - d0) / h
        return g


def _direction(rng: np.random.Generator, dof: int, *away: np.ndarray) -> np.ndarray:
    """A random unit-max-norm direction orthogonal to each of `away`."""
    v = rng.normal(size=dof)
    for a in away:
        n = float(a @ a)
        if n > 0:
            v -= (v @ a) / n * a
    return v / np.abs(v).max()


def _around(rng: np.random.Generator, x: np.ndarray, v: np.ndarray, half: float):
    """A segment of length 2 half along v through x, x anywhere in its middle 80 %.

    Never at the middle by construction: a bisecting certificate asks the middle first.
    """
    a = half * rng.uniform(0.2, 1.8)
    qa, qb = x - a * v, x + (2.0 * half - a) * v
    return (qb, qa) if rng.random() < 0.5 else (qa, qb)


def contact_motions(scene: Scene, kind: str):
    """A `graze` or `near` motion at a fresh contact, or None where none was found."""
    found = scene.contact()
    if found is None:
        return None
    q, d, t, k, slope = found
    rng = scene.rng
    self_pair = not scene.coal.pairs[k].b_is_obstacle
    # tangent to the contact (orthogonal to the distance's gradient): the joint-space line
    # bends in the workspace, so it dips into the contact and out again, or passes it by
    if kind == "graze":
        gap = -float(np.exp(rng.uniform(np.log(1e-5), np.log(3e-3))))
        half = rng.uniform(0.01, 0.06)
    else:
        gap = float(np.exp(rng.uniform(np.log(2e-5), np.log(NEAR))))
        half = rng.uniform(0.005, 0.03)
    x = q + (t - gap / slope) * d
    v = _direction(rng, scene.robot.dof, scene.gradient(x, k))
    qa, qb = _around(rng, x, v, half)
    if not (scene.free(qa) and scene.free(qb)):
        scene.misses["ends collide"] += 1
        return None
    return Motion(kind, qa, qb, self_pair, gap)


def plate_world(robot: Robot, world: World, rng: np.random.Generator, count: int):
    """`world` with `count` thin plates (1-5 mm) through robot bodies at random free states.

    Returns (world, [(state, plate thickness)]): each state has a plate through a body.
    """
    base = CoalChecker(robot, world)
    gm = robot.collision_model
    gd = pin.GeometryData(gm)
    data = robot.model.createData()
    placed = []
    for q in (robot.space.random_configuration(rng), robot.space.random_configuration(rng)):
        pin.framesForwardKinematics(robot.model, data, robot.space.q_pin(q))
        pin.updateGeometryPlacements(robot.model, data, gm, gd)
        placed.append(np.array([M.translation for M in gd.oMg]))
    # the bodies the planning joints move (not a fixed torso or head)
    moving = np.flatnonzero(np.linalg.norm(placed[0] - placed[1], axis=1) > 1e-6)
    obstacles, seeds = list(world.obstacles), []
    while len(seeds) < count:
        q = robot.space.random_configuration(rng)
        if not base.is_valid(q):
            continue
        pin.framesForwardKinematics(robot.model, data, robot.space.q_pin(q))
        pin.updateGeometryPlacements(robot.model, data, gm, gd)
        p = gd.oMg[int(rng.choice(moving))].translation
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        R = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), n).matrix()
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, p
        h = float(rng.uniform(1e-3, 5e-3))
        plate = Obstacle(f"plate_{len(seeds)}", Box((0.08, 0.08, h)), T)
        # a body short motions move clear of it (not a fixed one, nor one that only the
        # torso lift carries): some of 20 motions through q end clear of the plate
        alone = CoalChecker(robot, World((plate,), world.allowed))
        ends = (_around(rng, q, _direction(rng, robot.dof), 0.15) for _ in range(20))
        if not any(alone.is_valid(a) and alone.is_valid(b) for a, b in ends):
            continue
        obstacles.append(plate)
        seeds.append((q, h))
    return World(tuple(obstacles), world.allowed), seeds


def plate_motion(scene: Scene, q: np.ndarray, h: float):
    """A motion through state q (a plate through a body there), ends free."""
    v = _direction(scene.rng, scene.robot.dof)
    half = scene.rng.uniform(0.05, 0.25)
    qa, qb = _around(scene.rng, q, v, half)
    if not (scene.free(qa) and scene.free(qb)):
        scene.misses["ends collide"] += 1
        return None
    return Motion("plate", qa, qb, False, h)


def dense_truth(scene: Scene, m: Motion, step: float, *, full: bool) -> Truth:
    """The dense exact check (coal) at most `step` [rad] per joint.

    With `full`, every colliding stretch is bisected to 1e-9 of the motion and the
    largest pair motion over one is returned (for a certificate that passed the motion).
    """
    d = scene.robot.space.difference(m.qa, m.qb)
    n = max(1, int(np.ceil(np.abs(d).max() / step)))
    ts = np.arange(n + 1) / n
    bad = []
    for i, t in enumerate(ts):
        if not scene.coal.is_valid(m.qa + t * d):
            bad.append(i)
            if not full:
                return Truth(True, i + 1)
    if not bad:
        return Truth(False, n + 1)
    worst, pair = 0.0, None
    runs = np.split(np.array(bad), np.flatnonzero(np.diff(bad) > 1) + 1)
    for run in runs:
        lo = _edge(scene, m.qa, d, ts[run[0] - 1], ts[run[0]])
        hi = _edge(scene, m.qa, d, ts[run[-1] + 1], ts[run[-1]])
        mid = m.qa + ts[run[len(run) // 2]] * d
        k = scene.colliding_pair(mid)
        rate = (
            float(scene.W[k] @ np.abs(d)) if k is not None else float((scene.W @ np.abs(d)).max())
        )
        if rate * (hi - lo) >= worst:
            worst = rate * (hi - lo)
            pair = scene.coal.pairs[k].names if k is not None else None
    return Truth(True, n + 1, worst, pair)


def _edge(scene: Scene, qa, d, t_free: float, t_hit: float) -> float:
    """The boundary between a free and a colliding parameter, to 1e-9."""
    for _ in range(60):
        if abs(t_hit - t_free) < 1e-9:
            break
        m = 0.5 * (t_free + t_hit)
        if scene.coal.is_valid(qa + m * d):
            t_free = m
        else:
            t_hit = m
    return t_hit


def fcl_dense(scene: Scene, m: Motion, step: float) -> bool:
    """python-fcl at the same states: True if any collides."""
    d = scene.robot.space.difference(m.qa, m.qb)
    n = max(1, int(np.ceil(np.abs(d).max() / step)))
    return any(not scene.fcl.is_valid(m.qa + (i / n) * d) for i in range(n + 1))


@dataclass
class Tally:
    """Verdict counts of one checker on one robot."""

    motions: int = 0
    colliding: int = 0  # by the dense check
    certified: int = 0
    found_collision: int = 0
    uncertified_other: int = 0  # neither certified nor a collision found (deadline, budget)
    certified_but_collides: int = 0  # every such motion
    certified_but_collides_beyond_tolerance: int = 0  # the failures
    collides_but_free: int = 0  # a collision state python-fcl and the dense check find free
    missed_collision_confirmed_by_dense: int = 0  # not certified, collision found, dense free
    near_free: int = 0
    near_free_certified: int = 0
    self_motions: int = 0
    worst_stretch: float = 0.0  # [m] largest pair motion of a colliding stretch certified
    seconds: float = 0.0
    by_kind: dict = field(default_factory=lambda: {k: [0, 0, 0] for k in KINDS})


def audit_motion(
    scene: Scene, m: Motion, rule: CertificateRule, step: float, tallies, fcl_share, log
):
    """Certify `m` with both checkers, compare with the dense check; update the tallies."""
    verdicts = {}
    for name in CHECKERS:
        checker = scene.hierarchy if name == "hierarchy" else scene.coal
        t0 = time.perf_counter()
        verdicts[name] = checker.certify_motion(m.qa, m.qb, rule)
        tallies[name].seconds += time.perf_counter() - t0
    passed = any(v.certified for v in verdicts.values())
    truth = dense_truth(scene, m, step, full=passed)
    fcl_checked = scene.rng.random() < fcl_share
    fcl_hit = fcl_dense(scene, m, step) if fcl_checked or (passed and truth.collides) else None
    if fcl_hit is not None and fcl_hit != truth.collides:
        log.append(
            {
                "event": "dense coal and python-fcl disagree",
                "kind": m.kind,
                "scene": scene.name,
                "coal": truth.collides,
                "fcl": fcl_hit,
                "qa": m.qa.tolist(),
                "qb": m.qb.tolist(),
            }
        )
    near = m.kind == "near" and not truth.collides and m.gap <= NEAR
    for name, v in verdicts.items():
        t = tallies[name]
        t.motions += 1
        t.colliding += truth.collides
        t.self_motions += m.self_pair
        t.by_kind[m.kind][0] += 1
        t.by_kind[m.kind][1] += truth.collides
        t.by_kind[m.kind][2] += v.certified
        if v.certified:
            t.certified += 1
            if truth.collides:
                t.certified_but_collides += 1
                t.worst_stretch = max(t.worst_stretch, truth.stretch_motion)
                beyond = truth.stretch_motion > rule.tolerance
                t.certified_but_collides_beyond_tolerance += beyond
                log.append(
                    {
                        "event": "certified but collides",
                        "checker": name,
                        "kind": m.kind,
                        "scene": scene.name,
                        "stretch_motion": truth.stretch_motion,
                        "beyond_tolerance": bool(beyond),
                        "pair": truth.pair,
                        "fcl_collides": fcl_hit,
                        "qa": m.qa.tolist(),
                        "qb": m.qb.tolist(),
                    }
                )
        elif v.collides:
            t.found_collision += 1
            if not truth.collides:
                checker = scene.hierarchy if name == "hierarchy" else scene.coal
                if scene.fcl.is_valid(v.state) and scene.coal.is_valid(v.state):
                    t.collides_but_free += 1
                    log.append(
                        {
                            "event": "collides but free",
                            "checker": name,
                            "kind": m.kind,
                            "scene": scene.name,
                            "t": v.t,
                            "qa": m.qa.tolist(),
                            "qb": m.qb.tolist(),
                            "pairs": checker.colliding_pairs(v.state),
                        }
                    )
                else:
                    t.missed_collision_confirmed_by_dense += 1
        else:
            t.uncertified_other += 1
        if near:
            t.near_free += 1
            t.near_free_certified += v.certified


def robot_scenes(robot_name: str, args):
    """[(name, robot, world)] of a robot: its scenes, the empty world, a world of plates."""
    out = []
    if robot_name == "panda":
        spec = load_scene(os.path.join(ROOT, "scenes", "panda_shelf.yaml"))
        out.append(("panda_shelf", spec.robot, spec.world))
        if os.path.isfile(os.path.join(args.panda, "panda.urdf")):
            suite = MbmSuite(args.panda)
            for fam in ("bookshelf_thin_panda", "cage_panda"):
                p = suite.problem(fam, 1)
                out.append((f"mbm {fam} 1", p.robot, p.world))
    elif robot_name == "fetch":
        if not os.path.isfile(os.path.join(args.fetch, "fetch.urdf")):
            return []
        suite = MbmSuite(args.fetch)
        for fam in ("bookshelf_small_fetch", "table_pick_fetch"):
            p = suite.problem(fam, 1)
            out.append((f"mbm {fam} 1", p.robot, p.world))
    else:
        spec = load_scene(os.path.join(ROOT, "scenes", "baxter_shelf.yaml"))
        out.append(("baxter_shelf", spec.robot, spec.world))
    return out


def audit_robot(robot_name: str, args, rule, log) -> dict | None:
    rng = np.random.default_rng(args.seed)
    scenes = robot_scenes(robot_name, args)
    if not scenes:
        return None
    robot = scenes[0][1]
    worlds = [Scene(n, r, w, rng) for n, r, w in scenes]
    worlds.append(
        Scene("no obstacles (self contacts)", robot, World((), scenes[0][2].allowed), rng)
    )
    pw, seeds = plate_world(robot, scenes[0][2], rng, 6)
    plates = Scene(f"{scenes[0][0]} + {len(seeds)} plates", robot, pw, rng)
    tallies = {name: Tally() for name in CHECKERS}

    def row() -> dict:
        return {
            "robot": robot_name,
            "dof": robot.dof,
            "scenes": [w.name for w in worlds] + [plates.name],
            "checkers": {k: asdict(v) for k, v in tallies.items()},
        }

    made, contacts, tries = 0, 0, 0
    while made < args.n and tries < 50 * args.n:
        tries += 1
        if made % 5 == 4:  # a fifth of the motions cross plates
            q, h = seeds[tries % len(seeds)]
            scene, m = plates, plate_motion(plates, q, h)
        else:
            kind = "graze" if contacts % 2 == 0 else "near"
            # a quarter of the contacts in the world without obstacles: self contacts
            i = (contacts // 2) % (len(worlds) - 1)
            scene = worlds[-1] if contacts % 8 >= 6 else worlds[i]
            m = contact_motions(scene, kind)
        if m is None:
            continue
        audit_motion(scene, m, rule, args.step, tallies, args.fcl_share, log)
        made += 1
        contacts += m.kind != "plate"
        if made % 100 == 0 and args.json:  # a run cut short still reports what it did
            _write(args.json + ".partial", rule, args.step, [row()], log)
        if made % 500 == 0:
            print(f"{robot_name}: {made} motions", file=sys.stderr, flush=True)
    for w in [*worlds, plates]:
        print(f"{robot_name}: {w.name}: constructions that failed: {w.misses}", flush=True)
    return row()


def _write(path: str, rule: CertificateRule, step: float, rows: list[dict], log, total=None):
    with open(path, "w", encoding="utf-8") as f:
        out = {"tolerance": rule.tolerance, "step": step, "robots": rows, "events": log}
        if total is not None:
            out["total"] = total
        json.dump(out, f, indent=1)
        f.write("\n")


def report(rows: list[dict], log: list[dict], rule: CertificateRule, step: float) -> dict:
    """Print the table of `rows` and return the totals."""
    print(f"certificate tolerance {rule.tolerance:g} m, dense step {step:g} rad per joint")
    head = (
        f"{'robot':8s}{'checker':11s}{'motions':>8s}{'collide':>8s}{'certif':>8s}"
        f"{'cert+coll':>10s}{'>tol':>6s}{'coll+free':>10s}{'other':>7s}"
        f"{'near cert':>16s}{'self':>6s}{'worst um':>9s}{'ms/motion':>10s}"
    )
    print(head)
    total = {
        "motions": 0,
        "failures": 0,
        "certified_but_collides": 0,
        "collides_but_free": 0,
        "near_free": 0,
        "near_free_certified": 0,
    }
    for r in rows:
        for name, t in r["checkers"].items():
            share = t["near_free_certified"] / max(t["near_free"], 1)
            print(
                f"{r['robot']:8s}{name:11s}{t['motions']:>8d}{t['colliding']:>8d}"
                f"{t['certified']:>8d}{t['certified_but_collides']:>10d}"
                f"{t['certified_but_collides_beyond_tolerance']:>6d}{t['collides_but_free']:>10d}"
                f"{t['uncertified_other']:>7d}"
                f"{t['near_free_certified']:>6d}/{t['near_free']:<5d}{100 * share:>4.0f}%"
                f"{t['self_motions']:>6d}{1e6 * t['worst_stretch']:>9.2f}"
                f"{1e3 * t['seconds'] / max(t['motions'], 1):>10.2f}"
            )
            if name == "hierarchy":
                total["motions"] += t["motions"]
            total["failures"] += t["certified_but_collides_beyond_tolerance"]
            total["certified_but_collides"] += t["certified_but_collides"]
            total["collides_but_free"] += t["collides_but_free"]
            total["near_free"] += t["near_free"]
            total["near_free_certified"] += t["near_free_certified"]
    total["near_free_certified_share"] = total["near_free_certified"] / max(total["near_free"], 1)
    print(
        f"total: {total['motions']} motions per checker; certified but colliding beyond the "
        f"tolerance: {total['failures']} (within it: "
        f"{total['certified_but_collides'] - total['failures']}); found colliding but free: "
        f"{total['collides_but_free']}; near-contact free certified: "
        f"{100 * total['near_free_certified_share']:.1f} %"
    )
    fcl_disagree = sum(1 for e in log if e["event"].startswith("dense coal"))
    print(f"dense coal vs python-fcl disagreements: {fcl_disagree}")
    total["fcl_disagreements"] = fcl_disagree
    return total


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=3400, help="motions per robot")
    ap.add_argument("--robots", nargs="*", default=["panda", "fetch", "baxter"])
    ap.add_argument("--panda", default=os.path.join(ROOT, "..", "shared", "mbm", "panda"))
    ap.add_argument("--fetch", default=os.path.join(ROOT, "..", "shared", "mbm", "fetch"))
    ap.add_argument("--mbm", default=None, help="MBM Panda folder (as --panda)")
    ap.add_argument("--step", type=float, default=2e-4, help="dense check step per joint [rad]")
    ap.add_argument(
        "--fcl-share", type=float, default=0.02, help="motions re-checked by python-fcl"
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--merge",
        nargs="*",
        default=None,
        metavar="JSON",
        help="print the table of earlier runs' --json files together (no audit)",
    )
    ap.add_argument("--json", default=None, metavar="OUT")
    args = ap.parse_args()
    if args.mbm:
        args.panda = args.mbm
        args.fetch = os.path.join(os.path.dirname(os.path.abspath(args.mbm)), "fetch")
    warnings.simplefilter("ignore", DeprecationWarning)
    rule = MotionCheckSettings().certificate_rule  # the rule planning certifies with
    log: list[dict] = []
    if args.merge:
        runs = []
        for path in args.merge:
            with open(path, encoding="utf-8") as f:
                runs.append(json.load(f))
        rows = [r for run in runs for r in run["robots"]]
        log = [e for run in runs for e in run["events"]]
    else:
        rows = [r for name in args.robots if (r := audit_robot(name, args, rule, log)) is not None]
    total = report(rows, log, rule, args.step)
    if args.json:
        _write(args.json, rule, args.step, rows, log, total)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
