"""Path simplification: shortcutting and corner smoothing, every new segment checked.

With a checker whose decisions are compiled (`CompiledDecisions`, with `PairClearance`
for the certificates) and certified paths, the whole simplification runs compiled
(`planner.planning.shortcut`), its work set by path quality. Otherwise, in Python: a
candidate segment is first checked coarsely (bisection order at the planning step:
most failing shortcuts are rejected after a few checks), then by the fine (certified)
validator; only segments that pass both enter the path. Randomness comes from a
numpy generator seeded by the plan's seed, so simplification is deterministic.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from planner.collision import CertificateRule, CompiledDecisions, PairClearance
from planner.collision.hierarchy import HierarchySettings
from planner.model.robot import Robot
from planner.planning import shortcut as compiled_shortcut
from planner.planning.joint_runners import MotionChecks
from planner.planning.motion import CertifiedSegmentValidator, SegmentValidator
from planner.planning.pipeline import ShortcutChoice, shortcut
from planner.planning.shortcut import ShortcutSettings

SegmentCheck = Callable[..., bool]  # check(qa, qb, *, deadline=None) -> bool


@dataclass(frozen=True)
class SimplifySettings:
    """Knobs of `simplify_path`."""

    time_limit: float = 1.0  # [s]
    shortcut_attempts: int = 30  # random shortcuts between points anywhere on the path
    smoothing_passes: int = 2  # passes of corner cutting (each doubles the interior vertices)
    min_segment: float = 0.02  # [rad] corners closer than this to a neighbour are not cut


class _Checks:
    """Coarse-then-fine segment checks with a time limit."""

    def __init__(self, coarse: SegmentCheck, fine: SegmentCheck, deadline: float):
        self.coarse = coarse
        self.fine = fine
        self.deadline = deadline

    def expired(self) -> bool:
        return time.perf_counter() > self.deadline

    def __call__(self, qa: np.ndarray, qb: np.ndarray) -> bool:
        d = self.deadline  # a check cut short by the time limit rejects the new segment
        return self.coarse(qa, qb, deadline=d) and self.fine(qa, qb, deadline=d)


def _reduce_vertices(robot: Robot, path: list[np.ndarray], ok: _Checks) -> list[np.ndarray]:
    """Greedy: from each kept vertex, jump to the farthest vertex it sees directly."""
    out = [path[0]]
    i = 0
    n = len(path)
    while i < n - 1:
        j = n - 1
        while j > i + 1 and not ok.expired():
            if ok(path[i], path[j]):
                break
            j -= 1
        else:
            j = i + 1
        out.append(path[j])
        i = j
    return out


def _point_at(
    robot: Robot, path: list[np.ndarray], cum: np.ndarray, s: float
) -> tuple[int, np.ndarray]:
    """(segment index k, point) at arc length s along the path."""
    k = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(path) - 2))
    seg = cum[k + 1] - cum[k]
    t = 0.0 if seg <= 0 else (s - cum[k]) / seg
    return k, path[k] + t * robot.space.difference(path[k], path[k + 1])


def _arc_lengths(robot: Robot, path: list[np.ndarray]) -> np.ndarray:
    diff = robot.space.difference
    d = [np.linalg.norm(diff(a, b)) for a, b in zip(path[:-1], path[1:], strict=True)]
    return np.concatenate([[0.0], np.cumsum(d)])


def _pick_anywhere(robot: Robot):
    """Shortcut candidates between two points drawn uniformly along the path's arc length."""
    diff = robot.space.difference

    def pick(path: list[np.ndarray], rng: np.random.Generator) -> ShortcutChoice | None:
        cum = _arc_lengths(robot, path)
        total = cum[-1]
        if total <= 0:
            return None
        s1, s2 = np.sort(rng.uniform(0.0, total, 2))
        k1, p1 = _point_at(robot, path, cum, s1)
        k2, p2 = _point_at(robot, path, cum, s2)
        if k2 <= k1:  # both points on one segment: nothing to gain
            return None
        old = np.linalg.norm(diff(p1, path[k1 + 1])) + (cum[k2] - cum[k1 + 1])
        old += np.linalg.norm(diff(path[k2], p2))
        return ShortcutChoice(k1, p1, k2, p2, float(old))

    return pick


def _shortcuts(
    robot: Robot, path: list[np.ndarray], ok: _Checks, rng: np.random.Generator, attempts: int
) -> list[np.ndarray]:
    """Random shortcuts between two points of the path (not only vertices).

    The pieces p1 -> path[k1+1] and path[k2] -> p2 lie on checked segments: only the
    chord p1 -> p2 is new.
    """
    return shortcut(
        path,
        attempts=attempts,
        rng=rng,
        pick=_pick_anywhere(robot),
        connect=lambda p1, p2: [p1, p2] if ok(p1, p2) else None,
        length=lambda seg: float(_arc_lengths(robot, list(seg))[-1]),
        expired=ok.expired,
    )


def _smooth(
    robot: Robot, path: list[np.ndarray], ok: _Checks, passes: int, min_segment: float
) -> list[np.ndarray]:
    """Chaikin corner cutting: a corner becomes two points at 1/4 and 3/4 of its edges."""
    diff = robot.space.difference
    for _ in range(passes):
        if len(path) < 3 or ok.expired():
            break
        out = [path[0]]
        for i in range(1, len(path) - 1):
            prev, corner, nxt = path[i - 1], path[i], path[i + 1]
            a = corner + 0.25 * diff(corner, prev)
            b = corner + 0.25 * diff(corner, nxt)
            too_short = (
                min(np.linalg.norm(a - corner), np.linalg.norm(b - corner)) < min_segment / 4
            )
            # out[-1] -> a and b -> next lie on the old edges: only a -> b is new
            if not too_short and not ok.expired() and ok(a, b):
                out += [a, b]
            else:
                out.append(corner)
        out.append(path[-1])
        path = out
    return path


@dataclass(frozen=True)
class CompiledChecks:
    """What the compiled simplification checks with: the checker, the coarse step, the rule."""

    checker: CompiledDecisions  # with PairClearance
    rule: CertificateRule
    step: float  # [m] of point motion between coarse checks
    speed_bounds: np.ndarray
    refine_cap: float = HierarchySettings().refine_cap  # [m] the certificates' sphere refinement

    @staticmethod
    def of(checks: MotionChecks) -> CompiledChecks | None:
        """The compiled checks of a request, or None where simplification stays in Python.

        Compiled where segments are certified, the coarse check is discrete and the
        checker has compiled decisions and pair clearance on a robot with bounded joints
        (`MotionChecks.compiled`).
        """
        checker = checks.compiled
        fine, coarse = checks.fine, checks.coarse
        if (
            checker is None
            or not isinstance(checker, PairClearance)
            or not checks.certified
            or not isinstance(fine, CertifiedSegmentValidator)
            or not isinstance(coarse, SegmentValidator)
        ):
            return None
        # no exact distances for candidates: a chord that needs them grazes an obstacle
        # and is given up sooner (MBM Panda 700: 8 % less simplification, same lengths)
        rule = replace(fine.rule, exact_margin=0.0)
        return CompiledChecks(checker, rule, coarse.step, checks.speed_bounds)

    def warm_up(self) -> None:
        """Load (or compile) the compiled simplifier, outside any timed call."""
        compiled_shortcut.warm_up(self.checker, self.rule, self.refine_cap)

    def simplify(
        self, path: np.ndarray, seed: int, settings: ShortcutSettings | None = None
    ) -> tuple[np.ndarray, compiled_shortcut.ShortcutReport]:
        """`shortcut.simplify` of `path` with these checks: (path, what it spent)."""
        return compiled_shortcut.simplify(
            self.checker,
            path,
            self.rule,
            speed_bounds=self.speed_bounds,
            step=self.step,
            refine_cap=self.refine_cap,
            seed=seed,
            settings=settings,
        )


def simplify_path(
    robot: Robot,
    path: np.ndarray,
    coarse: SegmentCheck,
    fine: SegmentCheck,
    *,
    seed: int = 0,
    settings: SimplifySettings | None = None,
    compiled: CompiledChecks | None = None,
    shortcut_settings: ShortcutSettings | None = None,
) -> np.ndarray:
    """A shorter, smoother path between the same end points; every new segment passes both checks.

    `path` (N, dof) must already be valid segment by segment under `fine`. With
    `compiled`, the compiled simplification (`shortcut.simplify`, by `shortcut_settings`)
    replaces the Python one; its work is bounded by path quality, not by
    `settings.time_limit`.
    """
    if compiled is not None:
        out, _ = compiled.simplify(path, seed, shortcut_settings)
        return robot.space.wrap(out)
    settings = settings or SimplifySettings()
    ok = _Checks(coarse, fine, time.perf_counter() + settings.time_limit)
    rng = np.random.default_rng(seed)
    pts = [np.array(q, dtype=float) for q in path]
    pts = _reduce_vertices(robot, pts, ok)
    pts = _shortcuts(robot, pts, ok, rng, settings.shortcut_attempts)
    pts = _smooth(robot, pts, ok, settings.smoothing_passes, settings.min_segment)
    return robot.space.wrap(np.array(pts))
