"""Typed settings of a planning request: motion checks, planner, time limits, constrained planning.

Every default is written here once; string options are enums, validated when the settings
are made, so a typo in a scene or a script fails before any planning starts.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np

from planner.collision import Backend, CertificateRule, CollisionChecker, backend, make_checker
from planner.errors import InvalidValue, quote, warn
from planner.model.robot import Robot
from planner.planning.goal_sampling import GoalSamplingSettings
from planner.planning.manifold import NullSpaceStepSettings
from planner.planning.manifold_shortcut import ManifoldShortcutSettings
from planner.planning.planners import OMPL_EXPLORATION, Exploration, PlannerSettings, planner_spec
from planner.planning.problem import Problem
from planner.world.world import World, min_feature_size

E = TypeVar("E", bound=enum.Enum)

MAX_SEED = 2**63 - 1  # seeds are stored as SQLite INTEGER (int64)
MAX_TIME_LIMIT = 1e9  # [s] about 31.7 years: OMPL's clock overflows past about 7e9 s
# Smallest motion-check steps and certificate tolerance [m]: below them one motion check
# takes millions of collision checks and the planner stops answering.
MIN_PLANNING_STEP = 1e-3
MIN_VERIFY_STEP = 1e-4
MIN_CERTIFY_TOLERANCE = 1e-6
# default planning step: this many times the thinnest obstacle plus the thinnest link
PLANNING_STEP_FACTOR = 2.0


def choice(kind: type[E], value: object, what: str) -> E:
    """`value` as a member of enum `kind`; raise naming `what` and the known values."""
    try:
        return kind(value)
    except ValueError:
        known = ", ".join(str(m.value) for m in kind)
        raise InvalidValue(what, f"'{value}' is not one of {known}") from None


def _positive(v: object, what: str, unit: str = "", *, minimum: float = 0.0) -> None:
    if isinstance(v, bool) or not isinstance(v, int | float) or not (np.isfinite(v) and v > 0):
        raise InvalidValue(what, f"expected a positive number{unit}, got {quote(v)}")
    if v < minimum:
        raise InvalidValue(what, f"expected at least {minimum:g}{unit}, got {quote(v)}")


def _flag(v: object, what: str) -> None:
    if not isinstance(v, bool):
        raise InvalidValue(what, f"expected true or false, got {quote(v)}")


def checked_time_limit(v: object, what: str = "time_limit") -> float:
    """A planning time limit [s]: positive; `inf` or anything above `MAX_TIME_LIMIT` is that.

    OMPL's timed termination overflows beyond about 7e9 s and then stops at once, so
    a huge limit is capped at `MAX_TIME_LIMIT` (31.7 years: "until found" in practice);
    `inf` means "until found" and is capped without a warning, finite values with one.
    """
    if isinstance(v, bool) or not isinstance(v, int | float) or not v > 0:
        raise InvalidValue(
            what, f"expected a positive number of seconds (inf: until found), got {quote(v)}"
        )
    if v <= MAX_TIME_LIMIT:
        return float(v)
    if v != np.inf:
        warn(f"{what} {float(v):g} s is capped at {MAX_TIME_LIMIT:g} s (about 31.7 years)")
    return MAX_TIME_LIMIT


def checked_seed(v: object, what: str = "seed") -> int:
    """A random seed: an integer in [0, `MAX_SEED`] (it must fit a database's int64)."""
    if not isinstance(v, int) or isinstance(v, bool) or v < 0:
        raise InvalidValue(what, f"must be a non-negative integer, got {quote(v)}")
    if v > MAX_SEED:
        raise InvalidValue(what, f"must be at most 2**63 - 1 = {MAX_SEED}, got {quote(v)}")
    return v


@dataclass(frozen=True)
class MotionCheckSettings:
    """How finely motions are checked, as robot point motion between checked states.

    `planning_step=None` takes twice the thinnest obstacle dimension plus the thinnest
    robot link, clamped to [1 cm, 20 cm]. At once that sum, a link could not jump
    through an obstacle between two checked states without overlapping it in one of
    them (for straight-ish motions); at twice it sometimes can, and the certification
    catches it. The planning step is a speed knob only: every returned path is certified
    (or, with `certify=False`, checked at `verify_step`) and failing segments are
    re-planned (compiled, `planner.planning.rrt_connect`). Twice was the fastest of
    1, 1.5, 2, 3 and 4 times on MBM Panda and Fetch problems (docs/benchmarks.md).
    """

    planning_step: float | None = None  # [m] during planning
    hierarchy: bool = True  # sphere covers in front of the exact check (coal backend)
    # certify clear stretches while planning, instead of discrete checks at the planning
    # step: slightly slower with the hierarchy on the MBM Panda and Fetch problems (its
    # discrete checks are batched and cheap), much slower without it
    planning_margins: bool = False
    certify: bool = True  # certify returned paths (coal backend); else discrete at verify_step
    certify_tolerance: float = 1e-4  # [m] motion below which a certified interval stops splitting
    # [m] largest certificate margin asked of the exact meshes (0: none, but of the pairs
    # whose hulls touch; docs/benchmarks.md, "Choices behind the defaults": behind the
    # sphere covers none is faster)
    exact_margin: float = 0.0
    verify_step: float = 0.002  # [m] discrete verification step (python-fcl, or certify=False)
    backend: Backend = Backend.COAL
    convex_hulls: bool = False  # check link meshes as their convex hulls (conservative)

    def __post_init__(self):
        _positive(self.verify_step, "motion setting 'verify_step'", " m", minimum=MIN_VERIFY_STEP)
        _positive(
            self.certify_tolerance,
            "motion setting 'certify_tolerance'",
            " m",
            minimum=MIN_CERTIFY_TOLERANCE,
        )
        m = self.exact_margin
        if isinstance(m, bool) or not isinstance(m, int | float) or not m >= 0:
            raise InvalidValue(
                "motion setting 'exact_margin'",
                f"expected a number >= 0 [m] (inf: all), got {quote(m)}",
            )
        if self.planning_step is not None:
            _positive(
                self.planning_step,
                "motion setting 'planning_step'",
                " m",
                minimum=MIN_PLANNING_STEP,
            )
        for name in ("hierarchy", "planning_margins", "certify", "convex_hulls"):
            _flag(getattr(self, name), f"motion setting '{name}'")
        object.__setattr__(self, "backend", backend(self.backend))

    @property
    def certificate_rule(self) -> CertificateRule:
        """The rule returned paths are certified by (`certify_tolerance`, `exact_margin`)."""
        return CertificateRule(self.certify_tolerance, exact_margin=self.exact_margin)

    def checker(self, robot: Robot, world: World) -> CollisionChecker:
        """The collision checker these settings ask for, built for `robot` in `world`."""
        return make_checker(
            robot, world, self.backend, convex_hulls=self.convex_hulls, hierarchy=self.hierarchy
        )

    def resolved_planning_step(self, problem: Problem) -> float:
        """The planning step for this problem's world [m]."""
        if self.planning_step is not None:
            return float(self.planning_step)
        thin = min_feature_size(list(problem.world.obstacles)) + problem.robot.thinnest_link
        return float(np.clip(PLANNING_STEP_FACTOR * thin, 0.01, 0.20))


class Space(enum.StrEnum):
    """OMPL's constrained state spaces (Kingston, Moll and Kavraki, IJRR 2019)."""

    PROJECTED = "Projected"
    ATLAS = "Atlas"
    TANGENT_BUNDLE = "TangentBundle"


class Projection(enum.StrEnum):
    """How states are put on the manifold: Newton only, or Newton plus null-space clearance."""

    PLAIN = "plain"
    NULLSPACE = "nullspace"


@dataclass(frozen=True)
class ConstrainedSettings:
    """How a constrained problem is planned; `None` fields are chosen from the problem."""

    space: Space = Space.ATLAS  # solved every shelf-upright problem (docs/constraints.md)
    projection: Projection = Projection.NULLSPACE
    projection_tolerance: float | None = None  # on |F| of returned states; None: tolerance / 10
    planning_tolerance: float | None = None  # on |F| while planning (OMPL); None: tolerance / 2
    max_iterations: int = 30  # Newton iterations per projection
    delta: float | None = None  # [rad] OMPL's geodesic step while planning; None: the space's
    # default (constrained.DELTA); returned paths are re-checked at `densify_step`
    lambda_: float = 2.0  # OMPL: a geodesic may be at most lambda x the chord
    atlas_rho: float | None = None  # Atlas/TangentBundle chart radius; None: 0.2 x manifold dim
    atlas_epsilon: float = 0.05  # chart-to-manifold distance before a new chart (OMPL's)
    atlas_exploration: float | None = None
    slack: bool | None = None  # inequalities by slack variables; None: see constrained._use_slack
    densify_step: float = 0.1  # [rad] spacing of the returned path's states along the manifold
    check_step: float = 0.025  # [rad] residual sampling along returned segments
    residual_margin: float = 0.8  # sampled residuals must stay below this fraction of tolerance
    influence: float = 0.05  # [m] obstacles farther than this do not push the arm
    limit_weight: float = 0.5  # weight of the joint-range cost in the clearance objective
    nullspace: NullSpaceStepSettings = field(default_factory=NullSpaceStepSettings)
    nullspace_samples: bool = False  # Projected space: null-space step on every sample too
    sample_violation: float = 0.05  # |F| above which a state OMPL projects is taken for a sample
    clearance_sweeps: int = 1  # null-space sweeps over the returned path
    clearance_step: float = 0.05  # [rad] largest joint motion of a state per sweep
    # partial geodesic shortcuts on the verified path (planner.planning.manifold_shortcut):
    shortcut_attempts: int = 100  # at most this many
    shortcut_patience: int = 20  # stop after this many in a row without a gain
    shortcut_min_gain: float = 0.003  # of the path's length: a chord gaining less is skipped
    smoothing_passes: int = 0  # corner cutting on the manifold after the shortcuts
    ompl_simplify_fraction: float = 0.5  # of the simplification budget, for OMPL's simplifier
    clearance_margin: float = 0.002  # [m] states between the ends to obstacles: hulls, else meshes
    repair_space: Space = Space.ATLAS  # re-plans a segment failing verification
    # unsolved: the problem planned again without each of the first `separation_probes`
    # obstacles the evidence names, `separation_probe_time` [s] each (planner.planning.separation)
    separation_probes: int = 2
    separation_probe_time: float = 0.5

    def __post_init__(self):
        object.__setattr__(self, "space", choice(Space, self.space, "constrained space"))
        object.__setattr__(self, "repair_space", choice(Space, self.repair_space, "repair space"))
        object.__setattr__(self, "projection", choice(Projection, self.projection, "projection"))
        for name in (
            "delta",
            "projection_tolerance",
            "planning_tolerance",
            "atlas_rho",
            "atlas_epsilon",
            "densify_step",
            "separation_probe_time",
        ):
            v = getattr(self, name)
            if v is not None:
                _positive(v, f"constrained setting '{name}'")
        v = self.separation_probes
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            name = "constrained setting 'separation_probes'"
            raise InvalidValue(name, f"must be an integer >= 0, got {quote(v)}")
        self.shortcut_settings()  # raise early on a bad shortcut knob
        lam = self.lambda_
        if isinstance(lam, bool) or not isinstance(lam, int | float) or not 1 < lam < np.inf:
            raise InvalidValue(
                "constrained setting 'lambda_'", f"must be > 1, got {quote(self.lambda_)}"
            )

    def shortcut_settings(self) -> ManifoldShortcutSettings:
        """The knobs of the shortcuts on the manifold."""
        return ManifoldShortcutSettings(
            max_attempts=self.shortcut_attempts,
            patience=self.shortcut_patience,
            min_gain=self.shortcut_min_gain,
            smoothing_passes=self.smoothing_passes,
        )


@dataclass(frozen=True)
class PlanSettings:
    """A planning request's knobs.

    `time_limit` bounds the solve, certification and repair; `check_budget` also stops
    the solve after that many collision checks, a limit that is the same on every
    machine (tests and reproducible benchmarks use it).
    """

    planner: str = "RRTConnect"
    time_limit: float = 10.0  # [s] for planning (simplification has its own budget); inf:
    # until found (capped at MAX_TIME_LIMIT, as is any larger value)
    seed: int = 0  # in [0, MAX_SEED]
    simplify: bool = True
    simplify_time: float = 1.0  # [s] budget for simplification; inf: its attempt counts only
    check_budget: int | None = None  # stop solving after this many collision checks
    # the planner's typed settings (`planners`; RRT-Connect's say whether it runs
    # compiled); None: the planner's defaults for the robot (`PlannerSpec.settings_for`)
    planner_settings: PlannerSettings | None = None
    motion: MotionCheckSettings = field(default_factory=MotionCheckSettings)
    goal_sampling: GoalSamplingSettings = field(default_factory=GoalSamplingSettings)
    constrained: ConstrainedSettings = field(default_factory=ConstrainedSettings)

    def __post_init__(self):
        if not isinstance(self.planner, str):
            raise InvalidValue("planner", f"expected a planner name, got {quote(self.planner)}")
        spec = planner_spec(self.planner)  # raise early on an unknown name
        ps = self.planner_settings
        if ps is not None and not isinstance(ps, spec.settings_type):
            raise InvalidValue(
                f"planner {self.planner}",
                f"settings must be {spec.settings_type.__name__}, got {type(ps).__name__}",
            )
        object.__setattr__(self, "time_limit", checked_time_limit(self.time_limit))
        checked_seed(self.seed)
        _flag(self.simplify, "simplify")
        if self.simplify_time != np.inf:
            _positive(self.simplify_time, "simplify_time", " of seconds")
        if self.check_budget is not None and (
            isinstance(self.check_budget, bool)
            or not isinstance(self.check_budget, int)
            or self.check_budget < 1
        ):
            raise InvalidValue(
                "check_budget", f"must be a positive integer, got {quote(self.check_budget)}"
            )


__all__ = [
    "MAX_SEED",
    "MAX_TIME_LIMIT",
    "OMPL_EXPLORATION",
    "ConstrainedSettings",
    "Exploration",
    "MotionCheckSettings",
    "PlanSettings",
    "Projection",
    "Space",
    "checked_seed",
    "checked_time_limit",
    "choice",
]
