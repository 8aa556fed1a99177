"""Task-space constrained planning: OMPL's constrained state spaces over a constraint manifold.

The pipeline (`planner.planning.pipeline`) on the manifold, which `plan()` runs when a
problem has constraints:

1. stack the constraints and build the manifold `F(x) = 0` (`planner.planning.manifold`:
   an inequality row enters F as its violation, or through a slack variable); project the
   start and the goal onto it (an error if either is off by more than its tolerance) and
   check them like joint-space planning does;
2. solve with any joint-space planner in OMPL's `Projected`, `Atlas` or `TangentBundle`
   space (`planner.planning.ompl.ConstrainedSetup`). States between start and goal keep
   `clearance_margin` of hull distance to the obstacles;
3. simplify with OMPL's simplifier on the planner's own checks, then take the path along
   the space's geodesics, project every state, and check every straight segment between
   consecutive states: the residual of every constraint at `check_step` (a projected
   midpoint is inserted where it is too large) and collisions by
   `CertifiedSegmentValidator` (a clearance certificate); a failing segment is re-planned
   on the manifold at half the step;
4. shorten by partial shortcuts along geodesics (`planner.planning.manifold_shortcut`:
   two points anywhere on the path projected onto the manifold and joined by the
   discrete geodesic, every new piece passing the checks of 3) and, with
   `projection="nullspace"`, push the states near obstacles or joint limits away by
   null-space motion (a state is moved only if both of its segments still pass the
   checks of 3). OMPL's warnings during all of this are collected and summarised in
   one `PlannerWarning` per plan, with their cause and the setting to change
   (`planner.planning.ompl.messages`).

Every returned path therefore satisfies each constraint within its tolerance at every
state of its straight-line interpolation, and is certified collision-free.
`PlanResult.constrained` holds the residuals along the path (interpolated at 0.005 rad).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from planner.collision import CollisionChecker, PairClearance
from planner.constraints.base import Constraint
from planner.constraints.stack import StackedConstraint
from planner.errors import ConstraintNotSatisfied, InvalidValue, warn
from planner.kinematics.clearance import ClearanceField
from planner.model.reach import point_speed_bounds
from planner.planning.manifold import (
    Manifold,
    NullSpaceStep,
    ProjectionSettings,
    Projector,
)
from planner.planning.manifold_shortcut import ShortenStats, shorten
from planner.planning.motion import (
    CertifiedSegmentValidator,
    SegmentValidator,
    interpolate_path,
)
from planner.planning.ompl import ConstrainedSetup, OmplLog, chart_radius, explain, seed_ompl
from planner.planning.pipeline import Run, check_state, splice
from planner.planning.planners import PlannerSettings, planner_spec
from planner.planning.problem import JointGoal, Problem
from planner.planning.result import (
    ConstrainedReport,
    ConstraintResidual,
    PlanResult,
    PlanStatus,
)
from planner.planning.separation import ObstacleProbe, explore_separation
from planner.planning.settings import ConstrainedSettings, PlanSettings, Projection, Space

RESIDUAL_STEP = 0.005  # [rad] the step of the reported `max_residual` (as verify.recheck_path)

# [rad] OMPL's geodesic step while planning, per space, when the settings give none.
# OMPL's `interpolate()` on a constrained space walks the whole geodesic to the sampled
# state before taking the planner's range of it, and every step of that walk is a Python
# projection (Projected) or chart Newton solve (Atlas); in a cluttered scene at 0.1 rad
# the trees grew to 40-90 states in 5 s and Projected and Atlas timed out. At 0.5 rad
# (MBM shelf upright, 20 problems, 5 s) Projected solved 19, Atlas 20, TangentBundle 19
# (scripts/bench_constrained.py, docs/constraints.md). TangentBundle walks its charts
# lazily (no projection per step) and keeps 0.1: on the glass scene, where the held glass
# leaves centimetres of room, 0.5 solved 7/10 against 10/10 at 0.1. Motions are checked
# only at these states while planning; the returned path is densified at `densify_step`,
# certified, and a failing segment is re-planned, so the coarse step costs repairs, never
# correctness.
REPAIR_DELTA = 0.1  # [rad] the step of a whole re-plan after a coarse path failed
DELTA: dict[Space, float] = {
    Space.PROJECTED: 0.5,
    Space.ATLAS: 0.5,
    Space.TANGENT_BUNDLE: 0.1,
}


def _use_slack(constraint: Constraint, space: Space) -> bool:
    """True: slack variables for the inequality rows; False: their violations (0 inside) as F.

    Violations keep the ambient space the joint space and leave a state inside its region
    alone, so the Projected space never needs slacks. Atlas and TangentBundle build
    charts of dimension n - k from the Jacobian, every inequality row counted as an
    equality: a chart then slides along the region's level sets. For a cone or a slab
    (up to 2 inequality rows) that was 2 to 6 times faster than slacks on the glass scene
    (scripts/bench_constrained.py); with more rows the charts get too thin to explore
    the region (a MoveIt box region plus an orientation box leaves 2 of 7 dimensions),
    and slacks (charts of dimension n - equality rows) are used instead.
    """
    if space is Space.PROJECTED:
        return False
    rows = sum(int(region.free_rows.sum()) for _, region, _ in constraint.blocks)
    return rows > 2


def _stack(problem: Problem) -> Constraint:
    constraints = list(problem.constraints)
    for c in constraints:
        if not isinstance(c, Constraint):
            raise InvalidValue("problem.constraints", f"not a constraint: {c!r}")
    return constraints[0] if len(constraints) == 1 else StackedConstraint(constraints)


class _Manifold:
    """Everything one constrained plan shares: manifold, projections, checks, counters."""

    def __init__(
        self,
        problem: Problem,
        settings: PlanSettings,
        checker: CollisionChecker,
    ):
        cset = settings.constrained
        self.problem = problem
        self.robot = robot = problem.robot
        self.settings = cset
        if not isinstance(checker, PairClearance):
            raise InvalidValue(
                "collision backend",
                "constrained planning needs pair clearances (margins, certified motion), "
                f"which {checker.backend or type(checker).__name__} does not offer: use coal",
            )
        self.checker = checker
        self.constraint = _stack(problem)
        slack = cset.slack if cset.slack is not None else _use_slack(self.constraint, cset.space)
        self.manifold = Manifold(robot, self.constraint, slack=slack)
        self.n = self.manifold.n
        tmin = float(self.constraint.tolerances.min())
        tol = cset.projection_tolerance or tmin / 10
        self.projector = Projector(
            self.manifold, ProjectionSettings(tolerance=tol, max_iterations=cset.max_iterations)
        )
        # while planning, a looser projection (one Newton step less per geodesic state): the
        # returned path is re-projected with `projector` and verified against the tolerances
        self.plan_projector = Projector(
            self.manifold,
            ProjectionSettings(
                tolerance=cset.planning_tolerance or tmin / 2, max_iterations=cset.max_iterations
            ),
        )
        m = settings.motion
        self.planning_step = m.resolved_planning_step(problem)
        self.delta = float(cset.delta if cset.delta is not None else DELTA[cset.space])
        self.step = min(cset.densify_step, self.delta)
        self.fine = CertifiedSegmentValidator(robot, checker, m.certificate_rule)
        self._nullspace(problem, cset)
        self._obstacle_margins(cset)
        self.ends: list[np.ndarray] = []  # start and goal: only plain validity is asked of them
        self.coarse_margin = SegmentValidator(
            robot, self.valid, self.planning_step, speed_bounds=point_speed_bounds(robot)
        )
        self.inserted = 0
        self.shortened: ShortenStats | None = None
        self.screen_chords = True

    def _nullspace(self, problem: Problem, cset: ConstrainedSettings) -> None:
        """The clearance field and the null-space step, with `projection="nullspace"`."""
        self.nullspace = cset.projection is Projection.NULLSPACE
        self.nullspace_samples = self.nullspace and cset.nullspace_samples
        self.field: ClearanceField | None = None
        self.sample_step: NullSpaceStep | None = None
        if self.nullspace:
            self.field = ClearanceField(
                self.robot,
                problem.world,
                self.checker,
                influence=cset.influence,
                limit_weight=cset.limit_weight,
            )
            self.sample_step = NullSpaceStep(self.projector, self.field.objective, cset.nullspace)

    def _obstacle_margins(self, cset: ConstrainedSettings) -> None:
        """States between start and goal keep `clearance_margin` of hull distance to obstacles.

        The certificate of a segment costs about (motion / clearance) margin queries, so
        near-contact states would make certification crawl. Self pairs are checked as usual.
        """
        geoms = self.robot.collision_model.geometryObjects
        moving_obstacle = np.array(
            [p.b_is_obstacle and geoms[p.a].parentJoint > 0 for p in self.checker.pairs],
            dtype=bool,
        )
        self._m_obstacles = np.where(moving_obstacle, cset.clearance_margin, -1.0)
        self._margins = cset.clearance_margin > 0

    # -- checks --------------------------------------------------------------------------

    def valid(self, q: np.ndarray) -> bool:
        """Collision-free, `clearance_margin` from obstacles unless q is an end."""
        checker = self.checker
        if not self._margins or any(q[0] == e[0] and (q == e).all() for e in self.ends):
            return checker.is_valid(q)
        # the margin on the hulls first (self pairs ignored: link hulls often overlap where
        # the meshes do not), on the meshes where a hull is too coarse (a hand's or wrist's
        # hull reaches into a narrow shelf its meshes clear), then the plain check
        m = self._m_obstacles  # on the meshes the skipped pairs' -1 asks no more than is_valid
        clear = checker.is_valid_with_margins(q, m) or checker.is_valid_with_margins(
            q, m, exact=True
        )
        return clear and checker.is_valid(q)

    def valid_ambient(self, x: np.ndarray) -> bool:
        """OMPL's state validity on x = [q; slacks]: limits, slack regions, collisions."""
        q = x[: self.n]
        if np.any(q < self.robot.space.lower) or np.any(q > self.robot.space.upper):
            return False
        if self.manifold.balls and not self.manifold.in_regions(x, 1e-6):
            return False
        return bool(self.valid(q))

    def project_function(self, step: NullSpaceStep | None):
        """The projection OMPL calls: Newton, then (for samples, if asked) the null-space step.

        The Projected space projects both its samples and every state of a geodesic; only a
        state that starts far from the manifold (a sample: |F| > `sample_violation`) gets the
        null-space step, since moving geodesic states sideways would break the geodesic.
        """
        newton = self.plan_projector.newton
        if step is None or self.field is None:
            return newton
        near = self.field.near
        function = self.manifold.function
        n = self.n
        far2 = self.settings.sample_violation**2

        def project(x: np.ndarray) -> bool:
            F = function(x)
            sample = F.dot(F) > far2
            if not newton(x):
                return False
            if sample and near(x[:n]):
                step(x)
            return True

        return project

    def setup(
        self, space: Space, delta: float, planner: str, settings: PlannerSettings | None
    ) -> ConstrainedSetup:
        """An OMPL constrained set-up on this manifold with planner `planner`."""
        cset = self.settings
        nullspace_samples = space is Space.PROJECTED and self.nullspace_samples
        setup = ConstrainedSetup(
            self.manifold,
            self.project_function(self.sample_step if nullspace_samples else None),
            self.valid_ambient,
            space=space,
            tolerance=self.plan_projector.settings.tolerance,
            delta=delta,
            lambda_=cset.lambda_,
            rho=cset.atlas_rho,
            epsilon=cset.atlas_epsilon,
            exploration=cset.atlas_exploration,
        )
        setup.set_planner(planner, settings)
        return setup

    def on_manifold(self, q: np.ndarray, what: str) -> np.ndarray:
        """`x` on the manifold for configuration q; raise if q is off by more than a tolerance."""
        res = self.constraint.residuals(q)
        tols = self.constraint.tolerances
        bad = np.flatnonzero(res > tols)
        if bad.size:
            k = int(bad[np.argmax(res[bad] / tols[bad])])
            member = self.constraint.blocks[k][2]
            raise ConstraintNotSatisfied(what, member.name, float(res[k]), float(tols[k]))
        x = self.manifold.lift(q)
        if not self.projector.newton(x):
            raise ConstraintNotSatisfied(
                what, self.constraint.name, float(res.max()), float(tols.min())
            )
        check_state(self.problem, self.checker, x[: self.n], what)
        return x

    # -- checking returned segments (also `manifold_shortcut.ManifoldChecks`) ------------

    def project(self, x: np.ndarray) -> bool:
        """Project x onto the manifold in place, to the returned states' tolerance."""
        return self.projector.newton(x)

    def screen(self, xa: np.ndarray, xb: np.ndarray) -> bool:
        """The straight chord's coarse check, before the geodesic next to it is walked.

        Where the chord collides the geodesic most often does too, and finding that out
        costs a few checks, not a walk.
        """
        n = self.n
        return not self.screen_chords or self.coarse_margin.check(xa[:n], xb[:n])

    def piece(self, xa: np.ndarray, xb: np.ndarray) -> list[np.ndarray] | None:
        """`refine`: states to insert so that xa -> xb is in tolerance and certified, or None."""
        return self.refine(xa, xb)

    def geodesic(
        self, xa: np.ndarray, xb: np.ndarray, max_length: float
    ) -> list[np.ndarray] | None:
        """`geodesic_checked`."""
        return self.geodesic_checked(xa, xb, max_length)

    def segment_residual_ok(self, qa: np.ndarray, qb: np.ndarray) -> bool:
        """True if every state of the straight segment (at `check_step`) is within tolerance."""
        d = qb - qa
        k = max(2, int(np.ceil(np.linalg.norm(d) / self.settings.check_step)))
        t = np.arange(1, k) / k
        res = self.constraint.residuals_along(qa + t[:, None] * d)
        return bool(np.all(res <= self.settings.residual_margin * self.constraint.tolerances))

    def refine(self, xa: np.ndarray, xb: np.ndarray, depth: int = 0) -> list[np.ndarray] | None:
        """States to insert between xa and xb so that every piece is in tolerance and certified.

        [] if the straight segment passes; projected midpoints where the residual is too
        large; None if a piece is not collision-free (or cannot be brought into tolerance).
        """
        n = self.n
        qa, qb = xa[:n], xb[:n]
        if self.segment_residual_ok(qa, qb):
            return [] if self.fine.check(qa, qb) else None
        if depth >= 8:
            return None
        xm = 0.5 * (xa + xb)
        if not self.projector.newton(xm) or not self.checker.is_valid(xm[:n]):
            return None
        self.inserted += 1
        left = self.refine(xa, xm, depth + 1)
        if left is None:
            return None
        right = self.refine(xm, xb, depth + 1)
        if right is None:
            return None
        return [*left, xm, *right]

    def densify(self, X: np.ndarray) -> tuple[np.ndarray, list[int]]:
        """(states on the manifold `step` apart, indices k of failing segments k -> k+1)."""
        pts = [X[0]]
        bad: list[int] = []
        for xb in X[1:]:
            seg = self.projector.geodesic(pts[-1], xb, self.step)
            if seg is None:
                seg = np.array([pts[-1], xb])  # kept as one segment; verification decides
            for x in seg[1:]:
                extra = self.refine(pts[-1], x)
                if extra is None:
                    bad.append(len(pts) - 1)
                    pts.append(x)
                    continue
                pts += extra
                pts.append(x)
        return np.array(pts), bad

    def geodesic_checked(
        self, xa: np.ndarray, xb: np.ndarray, max_length: float = np.inf
    ) -> list[np.ndarray] | None:
        """A densified, verified geodesic xa -> xb (coarse collision check first), or None.

        None too if the geodesic's joint-space length exceeds `max_length`.
        """
        n = self.n
        coarse = self.coarse_margin.check
        seg = self.projector.geodesic(
            xa,
            xb,
            self.step,
            accept=lambda a, b: coarse(a[:n], b[:n]),
            max_length=max_length,
        )
        if seg is None:
            return None
        out = [seg[0]]
        for x in seg[1:]:
            extra = self.refine(out[-1], x)
            if extra is None:
                return None
            out += extra
            out.append(x)
        return out


# -- the pipeline --------------------------------------------------------------------------


def plan_constrained(
    problem: Problem, settings: PlanSettings, checker: CollisionChecker
) -> PlanResult:
    """Plan a path on which every constraint of `problem.constraints` holds (see the module doc)."""
    if not isinstance(problem.goal, JointGoal):
        raise InvalidValue(
            "goal", f"constrained planning needs a joint goal, got {type(problem.goal).__name__}"
        )
    if planner_spec(settings.planner).informed:
        raise InvalidValue(
            f"planner {settings.planner}",
            "uses informed sampling, which OMPL's constrained spaces do not support; "
            "choose e.g. RRTConnect or RRTstar",
        )
    ctx = _Manifold(problem, settings, checker)
    with OmplLog() as log:
        result = _plan(ctx, problem, settings)
    cset = settings.constrained
    note = explain(
        log.problems(),
        space=cset.space.value,
        rho=chart_radius(ctx.manifold.manifold_dim, cset.atlas_rho),
        delta=ctx.delta,
        tolerance=ctx.plan_projector.settings.tolerance,
    )
    if note is not None:
        warn(note)  # once per plan, whatever OMPL repeated
    return result


def _plan(ctx: _Manifold, problem: Problem, settings: PlanSettings) -> PlanResult:
    """The pipeline of the module docstring on `ctx`'s manifold."""
    checker = ctx.checker
    xs = ctx.on_manifold(problem.start, "start")
    goal = problem.goal
    assert isinstance(goal, JointGoal)  # plan_constrained refuses the others
    xg = ctx.on_manifold(goal.q, "goal")
    ctx.ends = [xs[: ctx.n].copy(), xg[: ctx.n].copy()]
    seed_ompl(settings.seed)
    cset = settings.constrained
    tolerance = float(settings.motion.certify_tolerance)
    run = Run(problem, settings, checker, ctx.planning_step, tolerance, certified=True)
    run.constrained = ConstrainedReport(cset.space.value, cset.projection.value, ctx.delta)
    raw, X = _solve(ctx, run, xs, xg)
    if raw is None or X is None:
        message = f"no path on the constraint manifold within {settings.time_limit:g} s"
        with run.simplifying():
            evidence = _separation(ctx, xs, xg, settings)
        run.constrained = replace(run.constrained, evidence=evidence.message())
        return run.result(PlanStatus.TIMEOUT, message=f"{message}; {evidence.message()}")
    dense: np.ndarray | None
    dense, bad = ctx.densify(X)
    if bad:
        dense = _repair(ctx, run, dense, bad)
    remaining = run.deadline - time.perf_counter()
    if dense is None and ctx.delta > REPAIR_DELTA and remaining > 0:
        # the coarse step let the path cross thin obstacles: plan again, checked finely
        ctx.delta = REPAIR_DELTA
        run.constrained = replace(run.constrained, delta=REPAIR_DELTA)
        raw_fine, X = _solve(ctx, run, xs, xg, remaining)
        if raw_fine is not None and X is not None:
            raw = raw_fine
            dense, bad = ctx.densify(X)
            if bad:
                dense = _repair(ctx, run, dense, bad)
    run.planning_done()
    n = ctx.n
    if dense is None:
        with run.simplifying():
            evidence = _separation(ctx, xs, xg, settings)
        run.constrained = replace(run.constrained, evidence=evidence.message())
        return run.result(
            PlanStatus.INVALID_PATH,
            raw_path=raw[:, :n],
            repaired=len(bad),
            message="the planner's path (checked every delta = "
            f"{ctx.delta:g} rad) failed verification and could not be repaired in time; "
            f"{evidence.message()}; a smaller `delta` checks motions more finely while planning",
        )
    assert run.planning_time is not None  # set by planning_done()
    with run.simplifying():
        budget = run.t0 + run.planning_time + settings.simplify_time
        if settings.simplify and len(dense) > 2:
            dense = _shortcut(ctx, dense, budget, settings.seed)
        if ctx.nullspace and len(dense) > 2:
            dense = _clearance_sweeps(ctx, dense, budget)
    path = dense[:, :n]
    run.constrained = _report(ctx, run.constrained, path)
    return run.result(PlanStatus.SOLVED, path=path, raw_path=raw[:, :n], repaired=len(bad))


def _separation(ctx: _Manifold, xs: np.ndarray, xg: np.ndarray, settings: PlanSettings):
    """What separates start and goal: explorations (simplification budget), then probes."""
    deadline = time.perf_counter() + settings.simplify_time
    found = explore_separation(
        ctx.projector,
        xs,
        xg,
        valid=ctx.valid,
        segment_valid=lambda qa, qb: ctx.coarse_margin.check(qa, qb),
        colliding=ctx.checker.colliding_pairs,
        joint_names=list(ctx.robot.joint_names),
        seed=settings.seed,
        expired=lambda: time.perf_counter() > deadline,
    )
    if found.connected or not settings.constrained.separation_probes:
        return found
    world = ctx.problem.world
    names = found.blocking_obstacles({o.name for o in world.obstacles})
    first = names[: settings.constrained.separation_probes]
    return replace(found, probes=tuple(_probe(ctx.problem, settings, name) for name in first))


def _probe(problem: Problem, settings: PlanSettings, obstacle: str) -> ObstacleProbe:
    """The problem planned again without `obstacle`, unsimplified, on the probe budget.

    A path found then says the obstacle separates start and goal (with it, no path was
    found in the time limit: evidence, not a proof); the probe itself probes no further.
    """
    cset = settings.constrained
    quick = replace(
        settings,
        time_limit=cset.separation_probe_time,
        simplify=False,
        constrained=replace(cset, separation_probes=0),
    )
    t0 = time.perf_counter()
    without = replace(problem, world=problem.world.without(obstacle))
    r = plan_constrained(without, quick, settings.motion.checker(problem.robot, without.world))
    return ObstacleProbe(obstacle, r.solved, time.perf_counter() - t0)


def _solve(
    ctx: _Manifold, run: Run, xs: np.ndarray, xg: np.ndarray, time_limit: float | None = None
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Solve, OMPL-simplify, and walk the geodesics: (raw waypoints, geodesic states), or Nones."""
    settings = run.settings
    planner_settings = planner_spec(settings.planner).manifold_settings(settings.planner_settings)
    setup = ctx.setup(settings.constrained.space, ctx.delta, settings.planner, planner_settings)
    try:
        setup.callbacks.exhausted = run.budget_spent()
        with run.solving():
            found = setup.solve_between(
                xs, xg, settings.time_limit if time_limit is None else time_limit
            )
        run.graph = setup.graph_size()
        if not found:
            return None, None
        raw = setup.waypoints()
        if settings.simplify and len(raw) > 2:
            # OMPL's simplifier first, on the planner's coarse checks: it is cheap and
            # the shorter path is what pays the dense verification below
            with run.simplifying():
                setup.simplify(settings.constrained.ompl_simplify_fraction * settings.simplify_time)
        return raw, setup.waypoints(along_geodesics=True)
    finally:
        setup.close()


def _repair(ctx: _Manifold, run: Run, dense: np.ndarray, bad: list[int]) -> np.ndarray | None:
    """Re-plan each failing segment, with two states either side, at half the step.

    The repair may use the planning time limit plus what OMPL's simplifier took.
    """
    deadline = run.deadline + run.simplify_time
    n = ctx.n

    def replan(xa: np.ndarray, xb: np.ndarray) -> np.ndarray | None:
        remaining = deadline - time.perf_counter()
        return _replan(ctx, xa, xb, remaining) if remaining > 0 else None

    # geodesic states were not checked on their own: end the window at valid ones
    return splice(dense, bad, replan, window=2, valid=lambda x: ctx.valid(x[:n]))


def _replan(ctx: _Manifold, xa: np.ndarray, xb: np.ndarray, time_limit: float) -> np.ndarray | None:
    """A verified dense path xa -> xb, planned in `repair_space` at delta / 2."""
    n = ctx.n
    ends = ctx.ends
    ctx.ends = [*ends, xa[:n].copy(), xb[:n].copy()]  # states of a checked path: plain validity
    try:
        setup = ctx.setup(ctx.settings.repair_space, ctx.delta / 2, "RRTConnect", None)
        try:
            if not setup.solve_between(xa, xb, time_limit):
                return None
            X = setup.waypoints(along_geodesics=True)
        finally:
            setup.close()
        dense, bad = ctx.densify(X)
    finally:
        ctx.ends = ends
    return None if bad else dense


def _shortcut(ctx: _Manifold, dense: np.ndarray, deadline: float, seed: int) -> np.ndarray:
    """Partial shortcuts along geodesics (`manifold_shortcut.shorten`), pieces checked as in 3."""
    out, ctx.shortened = shorten(
        dense,
        ctx,
        ctx.settings.shortcut_settings(),
        np.random.default_rng(seed),
        expired=lambda: time.perf_counter() > deadline,
    )
    return out


def _clearance_sweeps(ctx: _Manifold, dense: np.ndarray, deadline: float) -> np.ndarray:
    """Push the states near obstacles away by null-space motion, a little per sweep.

    A moved state is kept only if both of its segments still pass the residual and
    certified checks; small steps per sweep keep neighbouring states moving together.
    """
    field_ = ctx.field
    if field_ is None:
        return dense
    step = NullSpaceStep(
        ctx.projector,
        field_.objective,
        replace(
            ctx.settings.nullspace,
            steps=1,
            max_step=ctx.settings.clearance_step,
            min_step=ctx.settings.clearance_step / 4,
            check_improvement=False,  # one small gradient step; the checks below decide
        ),
    )
    n = ctx.n
    path = dense.copy()
    for _ in range(ctx.settings.clearance_sweeps):
        moved = 0
        for k in range(1, len(path) - 1):
            if time.perf_counter() > deadline:
                return path
            if not field_.near(path[k][:n]):
                continue
            x = path[k].copy()
            if not step(x) or not ctx.valid(x[:n]):
                continue
            if ctx.refine(path[k - 1], x) == [] and ctx.refine(x, path[k + 1]) == []:
                path[k] = x
                moved += 1
        if not moved:
            break
    return path


def _report(ctx: _Manifold, report: ConstrainedReport, path: np.ndarray) -> ConstrainedReport:
    """The residuals along `path` interpolated at 0.005 rad, and the counters."""
    constraint = ctx.constraint
    per = constraint.residuals_along(interpolate_path(ctx.robot, path, RESIDUAL_STEP)).max(axis=0)
    return replace(
        report,
        max_residual=float(per.max()),
        constraint_residuals=tuple(
            ConstraintResidual(c.name, float(v), float(c.tolerance))
            for (_, _, c), v in zip(constraint.blocks, per, strict=True)
        ),
        within_tolerance=bool(np.all(per <= constraint.tolerances)),
        inserted_midpoints=ctx.inserted,
        clearance_queries=ctx.field.query.queries if ctx.field is not None else None,
    )


__all__ = ["DELTA", "RESIDUAL_STEP", "plan_constrained"]
