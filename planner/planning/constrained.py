"""Task-space constrained planning: OMPL's constrained state spaces over a constraint manifold.

`plan_constrained()` is what `plan()` runs when a problem has constraints:

1. stack the constraints and build the manifold `F(x) = 0` (`planner.planning.manifold`: an
   inequality row enters F as its violation, or through a slack variable); project the
   start and the goal onto it (an error if either is off by more than its tolerance) and
   check them like `plan()` does;
2. solve with any joint-space planner in OMPL's `Projected`, `Atlas` or `TangentBundle`
   space (Kingston, Moll and Kavraki, "Exploring implicit spaces for constrained
   sampling-based planning", IJRR 2019); the constraint is a Python `ob.Constraint` with
   analytic Jacobians whose `project()` is our damped Newton projection. States between
   start and goal keep `clearance_margin` of hull distance to the obstacles;
3. simplify with OMPL's simplifier on the planner's own checks, then take the path along
   the space's geodesics, project every state, and check every straight segment between
   consecutive states: the residual of every constraint at `check_step` (a projected
   midpoint is inserted where it is too large) and collisions by
   `CertifiedSegmentValidator` (a clearance certificate); a failing segment is re-planned
   on the manifold at half the step;
4. shortcut along checked geodesics and, with `projection="nullspace"`, push the states
   near obstacles or joint limits away by null-space motion (a state is moved only if
   both of its segments still pass the checks of 3).

Every returned path therefore satisfies each constraint within its tolerance at every
state of its straight-line interpolation, and is certified collision-free.
`PlanResult.extras` holds `max_residual` (along the path interpolated at 0.005 rad),
`constraint_residuals`, `within_tolerance`, `space` and `projection`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import fields, replace
from typing import Any

import numpy as np
import ompl.base as ob
import ompl.geometric as og

from planner.collision import CollisionChecker
from planner.constraints.base import Constraint
from planner.constraints.stack import StackedConstraint
from planner.errors import ConstraintNotSatisfied, InvalidValue, PlannerFailure
from planner.kinematics.clearance import ClearanceField
from planner.planning.joint_space import check_state
from planner.planning.manifold import (
    Manifold,
    NullSpaceStep,
    ProjectionSettings,
    Projector,
)
from planner.planning.motion import (
    CertifiedSegmentValidator,
    SegmentValidator,
    interpolate_path,
    pair_motion_weights,
    path_length,
    point_speed_bounds,
)
from planner.planning.ompl_bridge import Callbacks, seed_ompl
from planner.planning.planners import allocate, planner_spec
from planner.planning.problem import JointGoal, Problem
from planner.planning.result import PlanResult, PlanStatus
from planner.planning.settings import ConstrainedSettings, PlanSettings, Projection, Space

RESIDUAL_STEP = 0.005  # [rad] the step of the reported `max_residual` (as verify.recheck_path)


# -- OMPL adapters (they never raise: errors are recorded and the planner stopped) ----------


class _OmplConstraint(ob.Constraint):
    """The manifold as an OMPL constraint; `project()` is our projection."""

    def __init__(self, manifold: Manifold, project, callbacks: Callbacks, tolerance: float):
        super().__init__(manifold.ambient_dim, manifold.k, tolerance)
        self._function = manifold.function
        self._jacobian = manifold.jacobian
        self._project = project
        self._callbacks = callbacks
        self.setMaxIterations(50)

    def function(self, x, out) -> None:
        """F(x), in place (x and out arrive as numpy arrays)."""
        try:
            self._function(x, out)
        except BaseException as e:  # noqa: BLE001 - must not propagate into OMPL
            self._callbacks.fail(e)
            out[:] = 1e6

    def jacobian(self, x, out) -> None:
        """dF/dx, in place."""
        try:
            self._jacobian(x, out)
        except BaseException as e:  # noqa: BLE001
            self._callbacks.fail(e)
            out[:] = 0.0

    def project(self, x) -> bool:
        """Project x in place (damped Newton, then the optional null-space step)."""
        try:
            return bool(self._project(x))
        except BaseException as e:  # noqa: BLE001
            self._callbacks.fail(e)
            return False


def _real_vector(lower: np.ndarray, upper: np.ndarray) -> ob.RealVectorStateSpace:
    space = ob.RealVectorStateSpace(len(lower))
    b = ob.RealVectorBounds(len(lower))
    for i, (lo, hi) in enumerate(zip(lower, upper, strict=True)):
        b.setLow(i, float(lo))
        b.setHigh(i, float(hi))
    space.setBounds(b)
    return space


class _Solver:
    """One OMPL constrained setup: ambient space, constraint, space, planner."""

    def __init__(self, ctx: _Context, space: str, delta: float, planner: str, planner_settings):
        self.ctx = ctx
        M = ctx.manifold
        self.N = M.ambient_dim
        self.callbacks = Callbacks()
        self.space_name = space
        sample_step = (
            ctx.sample_step if (space == Space.PROJECTED and ctx.nullspace_samples) else None
        )
        self.constraint = _OmplConstraint(
            M, ctx.make_project(sample_step), self.callbacks, ctx.plan_projector.settings.tolerance
        )
        rv = _real_vector(M.lower, M.upper)
        if space == Space.PROJECTED:
            self.css = ob.ProjectedStateSpace(rv, self.constraint)
            self.si = ob.ConstrainedSpaceInformation(self.css)
        elif space == Space.ATLAS:
            self.css = ob.AtlasStateSpace(rv, self.constraint)
            self.si = ob.ConstrainedSpaceInformation(self.css)
        else:
            self.css = ob.TangentBundleStateSpace(rv, self.constraint)
            self.si = ob.TangentBundleSpaceInformation(self.css)
        self._rv = rv
        self.css.setDelta(float(delta))
        self.css.setLambda(float(ctx.settings.lambda_))
        s = ctx.settings
        if space != Space.PROJECTED:
            # measured (scripts/bench_constrained.py): larger charts for larger manifolds;
            # OMPL's default (5 delta) stalls on the 7-dimensional cone manifold
            rho = s.atlas_rho or float(np.clip(0.2 * M.manifold_dim, 0.4, 1.5))
            self.css.setRho(rho)
            self.css.setEpsilon(float(s.atlas_epsilon))
            if s.atlas_exploration is not None:
                self.css.setExploration(float(s.atlas_exploration))
        self.ss = og.SimpleSetup(self.si)
        self.ss.setStateValidityChecker(ctx.validity_function(self.callbacks))
        self.planner = allocate(planner, self.si, planner_settings)
        self.ss.setPlanner(self.planner)
        self.planner_name = planner

    def close(self) -> None:
        """Let go of the OMPL objects and cut their links back to Python (as `plan()` does).

        A planner or space kept alive by a reference cycle in OMPL then holds a few OMPL
        objects, not the collision checker and the robot.
        """
        if self.ss is not None:
            try:
                self.ss.clear()
            except RuntimeError:
                pass
        self.constraint._function = self.constraint._jacobian = self.constraint._project = None
        self.constraint._callbacks = None
        self.callbacks.ptc = None
        self.ss = self.si = self.css = self.planner = self._rv = None
        self.ctx = None

    def graph_size(self) -> dict[str, int]:
        """States and motions of the planner's graph (as `plan()` reports them)."""
        graph = ob.PlannerData(self.si)
        self.planner.getPlannerData(graph)
        return {"graph_states": graph.numVertices(), "graph_motions": graph.numEdges()}

    def _state(self, x: np.ndarray):
        s = self.css.allocState()
        s.copy([float(v) for v in x])
        return s

    def solve(self, xa: np.ndarray, xb: np.ndarray, time_limit: float) -> bool:
        """True if an exact solution from xa to xb was found within the time limit."""
        self._start, self._goal = self._state(xa), self._state(xb)
        self.ss.setStartAndGoalStates(self._start, self._goal)
        if self.space_name != "Projected":
            self.css.anchorChart(self._start)
            self.css.anchorChart(self._goal)
        try:
            self.ss.setup()
        except RuntimeError as e:
            raise PlannerFailure(self.planner_name, str(e)) from None
        ptc = ob.timedPlannerTerminationCondition(max(float(time_limit), 1e-3))
        self.callbacks.ptc = ptc
        try:
            self.ss.solve(ptc)
        except RuntimeError as e:
            self.callbacks.raise_pending()
            raise PlannerFailure(self.planner_name, str(e)) from None
        self.callbacks.raise_pending()
        self._ends = xa, xb
        return bool(self.ss.haveExactSolutionPath())

    def waypoints(self, *, along_geodesics: bool = False) -> np.ndarray:
        """The solution's states (K, n + m); with `along_geodesics`, about delta apart.

        `PathGeometric.interpolate()` walks each edge the way the planner's motion checks
        did (charts for Atlas and TangentBundle, projections for Projected) and puts the
        states on the manifold, so a path densified from them follows what was checked.
        """
        path = og.PathGeometric(self.ss.getSolutionPath())
        if along_geodesics:
            path.interpolate()
        N = self.N
        X = np.array([[st[i] for i in range(N)] for st in path.getStates()], dtype=float)
        X[0], X[-1] = self._ends
        return X

    def simplify(self, time_limit: float) -> None:
        """OMPL's simplifier (vertex reduction, shortcuts, smoothing) on the solution, in place.

        Its motions are checked like the planner's (geodesics at delta), so this is the
        coarse stage: the result is densified and certified afterwards like any path.
        """
        ptc = ob.timedPlannerTerminationCondition(max(float(time_limit), 1e-3))
        self.callbacks.ptc = ptc
        try:
            self.ss.getPathSimplifier().simplify(self.ss.getSolutionPath(), ptc)
        except RuntimeError:
            self.callbacks.raise_pending()
        self.callbacks.raise_pending()


# -- the pipeline ------------------------------------------------------------------------


class _Context:
    """Everything one constrained plan shares: manifold, projector, checks, counters."""

    def __init__(
        self,
        problem: Problem,
        settings: PlanSettings,
        cset: ConstrainedSettings,
        checker: CollisionChecker,
    ):
        self.problem = problem
        self.robot = robot = problem.robot
        self.settings = cset
        self.plan_settings = settings
        self.checker = checker
        constraints = list(problem.constraints)
        for c in constraints:
            if not isinstance(c, Constraint):
                raise InvalidValue("problem.constraints", f"not a constraint: {c!r}")
        self.constraint = (
            constraints[0] if len(constraints) == 1 else StackedConstraint(constraints)
        )
        slack = cset.slack if cset.slack is not None else _use_slack(self.constraint, cset.space)
        self.manifold = Manifold(robot, self.constraint, slack=slack)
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
        r = point_speed_bounds(robot)
        self.delta = float(cset.delta)
        self.step = min(cset.densify_step, self.delta)
        if not hasattr(checker, "is_valid_with_margins"):
            raise InvalidValue(
                "collision backend",
                f"constrained planning needs the coal backend, got {checker.backend}",
            )
        W = pair_motion_weights(robot, checker.pairs)
        self.fine = CertifiedSegmentValidator(robot, checker, W, m.certify_tolerance)
        self.nullspace = cset.projection is Projection.NULLSPACE
        self.nullspace_samples = self.nullspace and cset.nullspace_samples
        self.field: ClearanceField | None = None
        self.sample_step: NullSpaceStep | None = None
        if self.nullspace:
            self.field = ClearanceField(
                robot,
                problem.world,
                checker,
                influence=cset.influence,
                limit_weight=cset.limit_weight,
            )
            self.sample_step = NullSpaceStep(self.projector, self.field.objective, cset.nullspace)
        self._lower, self._upper = robot.lower, robot.upper
        self._balls = bool(self.manifold.balls)
        # States between start and goal keep `clearance_margin` of hull distance to obstacles:
        # the certificate of a segment costs about (motion / clearance) margin queries, so
        # near-contact states would make certification crawl. Self pairs are checked as usual.
        geoms = robot.collision_model.geometryObjects
        moving_obstacle = np.array(
            [p.b_is_obstacle and geoms[p.a].parentJoint > 0 for p in checker.pairs], dtype=bool
        )
        self._m_obstacles = np.where(moving_obstacle, cset.clearance_margin, -1.0)
        self._margins = cset.clearance_margin > 0
        self.ends: list[np.ndarray] = []  # start and goal: only plain validity is asked of them
        self.coarse_margin = SegmentValidator(robot, self.valid, self.planning_step, speed_bounds=r)
        self.residual_checks = 0
        self.inserted = 0

    # -- callbacks ---------------------------------------------------------------------

    def valid(self, q: np.ndarray) -> bool:
        """Collision-free, `clearance_margin` (hulls) from obstacles unless q is an end."""
        checker = self.checker
        if not self._margins or any(q[0] == e[0] and (q == e).all() for e in self.ends):
            return checker.is_valid(q)
        # hull distance to obstacles first (self pairs ignored: link hulls often overlap
        # where the meshes do not), then the plain check (hulls, then meshes where they touch)
        return checker.is_valid_with_margins(q, self._m_obstacles) and checker.is_valid(q)

    def make_project(self, step: NullSpaceStep | None):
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
        n = self.manifold.n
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

    def validity_function(self, callbacks: Callbacks):
        """OMPL validity: joint limits, slack regions, collisions; never raises."""
        N, n = self.manifold.ambient_dim, self.manifold.n
        lower, upper, is_valid = self._lower, self._upper, self.valid
        in_regions, balls = self.manifold.in_regions, self._balls

        def valid(state) -> bool:
            try:
                x = np.array([state[i] for i in range(N)])
                q = x[:n]
                if np.any(q < lower) or np.any(q > upper):
                    return False
                if balls and not in_regions(x, 1e-6):
                    return False
                return bool(is_valid(q))
            except BaseException as e:  # noqa: BLE001 - must not propagate into OMPL
                callbacks.fail(e)
                return False

        return valid

    # -- start and goal ----------------------------------------------------------------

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
        check_state(self.problem, self.checker, x[: self.manifold.n], what)
        return x

    # -- checking returned segments ----------------------------------------------------

    def segment_residual_ok(self, qa: np.ndarray, qb: np.ndarray) -> bool:
        """True if every state of the straight segment (at `check_step`) is within tolerance."""
        d = qb - qa
        k = max(2, int(np.ceil(np.linalg.norm(d) / self.settings.check_step)))
        t = np.arange(1, k) / k
        self.residual_checks += k - 1
        res = self.constraint.residuals_along(qa + t[:, None] * d)
        return bool(np.all(res <= self.settings.residual_margin * self.constraint.tolerances))

    def refine(self, xa: np.ndarray, xb: np.ndarray, depth: int = 0) -> list[np.ndarray] | None:
        """States to insert between xa and xb so that every piece is in tolerance and certified.

        [] if the straight segment passes; projected midpoints where the residual is too
        large; None if a piece is not collision-free (or cannot be brought into tolerance).
        """
        n = self.manifold.n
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
        right = self.refine(xm, xb, depth + 1) if left is not None else None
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

    def geodesic_checked(self, xa: np.ndarray, xb: np.ndarray) -> np.ndarray | None:
        """A densified, verified geodesic xa -> xb (coarse collision check first), or None."""
        n = self.manifold.n
        coarse = self.coarse_margin.check
        seg = self.projector.geodesic(xa, xb, self.step, accept=lambda a, b: coarse(a[:n], b[:n]))
        if seg is None:
            return None
        out = [seg[0]]
        for x in seg[1:]:
            extra = self.refine(out[-1], x)
            if extra is None:
                return None
            out += extra
            out.append(x)
        return np.array(out)


def plan_constrained(
    problem: Problem,
    settings: PlanSettings | None = None,
    *,
    checker: CollisionChecker,
    constrained: ConstrainedSettings | None = None,
) -> PlanResult:
    """Plan a path on which every constraint of `problem.constraints` holds (see the module doc).

    `constrained` defaults to the settings attached to the problem's constraint list (a
    scene's `constraints:` mapping), else `ConstrainedSettings()`.
    """
    settings = settings or PlanSettings()
    cset = constrained or settings.constrained
    robot = problem.robot
    if not isinstance(problem.goal, JointGoal):
        raise InvalidValue(
            "goal", f"constrained planning needs a joint goal, got {type(problem.goal).__name__}"
        )
    spec = planner_spec(settings.planner)
    if spec.informed:
        raise InvalidValue(
            f"planner {settings.planner}",
            "uses informed sampling, which OMPL's constrained spaces do not support; "
            "choose e.g. RRTConnect or RRTstar",
        )
    ctx = _Context(problem, settings, cset, checker)
    xs = ctx.on_manifold(problem.start, "start")
    xg = ctx.on_manifold(problem.goal.q, "goal")
    n = ctx.manifold.n
    ctx.ends = [xs[:n].copy(), xg[:n].copy()]
    checks0 = checker.checks
    seed_ompl(settings.seed)
    t0 = time.perf_counter()
    deadline = t0 + settings.time_limit
    planner_settings = settings.planner_settings
    if planner_settings is None:
        # OMPL's default range (a fifth of the space's extent): on the manifold a long
        # extension costs little more than a short one (interpolation walks to the sample
        # anyway), and 1.5 rad was slower than 3 (scripts/bench_constrained.py)
        planner_settings = replace(
            planner_spec(settings.planner).settings_type(), **_no_range(settings.planner)
        )
    solver = _Solver(ctx, cset.space, ctx.delta, settings.planner, planner_settings)
    raw = X = None
    simplify_time = 0.0
    try:
        found = solver.solve(xs, xg, settings.time_limit)
        solve_time = time.perf_counter() - t0
        graph = solver.graph_size()
        if found:
            raw = solver.waypoints()
            if settings.simplify and len(raw) > 2:
                # OMPL's simplifier first, on the planner's coarse checks: it is cheap and
                # the shorter path is what pays the dense verification below
                t1 = time.perf_counter()
                solver.simplify(cset.ompl_simplify_fraction * settings.simplify_time)
                simplify_time = time.perf_counter() - t1
            X = solver.waypoints(along_geodesics=True)
    finally:
        solver.close()
    common = dict(
        planner=settings.planner,
        joint_names=tuple(robot.joint_names),
        solve_time=solve_time,
        planning_step=ctx.planning_step,
        verify_step=float(settings.motion.certify_tolerance),
        seed=settings.seed,
    )
    extras = {"space": cset.space, "projection": cset.projection, "delta": ctx.delta, **graph}
    empty = np.zeros((0, robot.dof))
    if raw is None or X is None:
        return PlanResult(
            PlanStatus.TIMEOUT,
            path=empty,
            raw_path=empty,
            planning_time=solve_time,
            simplify_time=0.0,
            validity_checks=checker.checks - checks0,
            planning_checks=checker.checks - checks0,
            path_length=0.0,
            raw_path_length=0.0,
            message=f"no path on the constraint manifold within {settings.time_limit:g} s",
            extras=extras,
            **common,
        )
    t2 = time.perf_counter()
    dense, bad = ctx.densify(X)
    repaired = len(bad)
    if bad:
        dense = _repair(ctx, dense, bad, deadline + simplify_time)
    planning_time = solve_time + time.perf_counter() - t2
    planning_checks = checker.checks - checks0
    if dense is None:
        return PlanResult(
            PlanStatus.INVALID_PATH,
            path=empty,
            raw_path=raw[:, :n],
            planning_time=planning_time,
            simplify_time=simplify_time,
            validity_checks=planning_checks,
            planning_checks=planning_checks,
            path_length=0.0,
            raw_path_length=path_length(robot, raw[:, :n]),
            repaired_segments=repaired,
            message="the planner's path failed verification and could not be repaired in time",
            extras=extras,
            **common,
        )
    t1 = time.perf_counter()
    budget = t1 + max(settings.simplify_time - simplify_time, 0.0)
    if settings.simplify and len(dense) > 2:
        dense = _shortcut(ctx, dense, budget, settings.seed)
    if ctx.nullspace and len(dense) > 2:
        dense = _clearance_sweeps(ctx, dense, budget)
    simplify_time += time.perf_counter() - t1
    path = dense[:, :n]
    extras.update(residual_report(ctx.constraint, robot, path))
    extras["inserted_midpoints"] = ctx.inserted
    if ctx.field is not None:
        extras["clearance_queries"] = ctx.field.query.queries
    return PlanResult(
        PlanStatus.SOLVED,
        path=path,
        raw_path=raw[:, :n],
        planning_time=planning_time,
        simplify_time=simplify_time,
        validity_checks=checker.checks - checks0,
        planning_checks=planning_checks,
        path_length=path_length(robot, path),
        raw_path_length=path_length(robot, raw[:, :n]),
        repaired_segments=repaired,
        extras=extras,
        **common,
    )


def _use_slack(constraint: Constraint, space: str) -> bool:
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
    if space == Space.PROJECTED:
        return False
    rows = sum(int(region.free_rows.sum()) for _, region, _ in constraint.blocks)
    return rows > 2


def _no_range(planner: str) -> dict[str, Any]:
    """Settings overrides that leave a planner's range at OMPL's default."""
    names = {f.name for f in fields(planner_spec(planner).settings_type)}
    return {"range": None} if "range" in names else {}


def residual_report(constraint: Constraint, robot, path: np.ndarray) -> dict[str, Any]:
    """`max_residual` and per-constraint maxima along `path` interpolated at 0.005 rad."""
    per = constraint.residuals_along(interpolate_path(robot, path, RESIDUAL_STEP)).max(axis=0)
    return {
        "max_residual": float(per.max()),
        "constraint_residuals": [
            {"name": c.name, "max_residual": float(v), "tolerance": c.tolerance}
            for (_, _, c), v in zip(constraint.blocks, per, strict=True)
        ],
        "within_tolerance": bool(np.all(per <= constraint.tolerances)),
    }


def _repair(
    ctx: _Context, dense: np.ndarray, bad: Sequence[int], deadline: float
) -> np.ndarray | None:
    """Re-plan each failing segment, with `window` states either side, at half the step."""
    pieces = []
    last = 0
    window = 2
    n = ctx.manifold.n
    for k in sorted(set(bad)):
        if k < last:
            continue  # inside the window of the previous repair
        a, b = max(last, k - window), min(len(dense) - 1, k + 1 + window)
        # geodesic states were not checked on their own: end the window at valid ones
        while a > last and not ctx.valid(dense[a][:n]):
            a -= 1
        while b < len(dense) - 1 and not ctx.valid(dense[b][:n]):
            b += 1
        pieces.append(dense[last : a + 1])
        remaining = deadline - time.perf_counter()
        if remaining <= 0:
            return None
        sub = _replan(ctx, dense[a], dense[b], remaining)
        if sub is None:
            return None
        pieces.append(sub[1:-1])
        last = b
    pieces.append(dense[last:])
    return np.vstack(pieces)


def _replan(ctx: _Context, xa: np.ndarray, xb: np.ndarray, time_limit: float) -> np.ndarray | None:
    """A verified dense path xa -> xb, planned in `repair_space` at delta / 2."""
    n = ctx.manifold.n
    ends = ctx.ends
    ctx.ends = [*ends, xa[:n].copy(), xb[:n].copy()]  # states of a checked path: plain validity
    try:
        solver = _Solver(ctx, ctx.settings.repair_space, ctx.delta / 2, "RRTConnect", None)
        try:
            if not solver.solve(xa, xb, time_limit):
                return None
            X = solver.waypoints(along_geodesics=True)
        finally:
            solver.close()
        dense, bad = ctx.densify(X)
    finally:
        ctx.ends = ends
    return None if bad else dense


def _shortcut(ctx: _Context, dense: np.ndarray, deadline: float, seed: int) -> np.ndarray:
    """Shortcuts along geodesics: replace dense[i..j] by a checked geodesic when it is shorter."""
    rng = np.random.default_rng(seed)
    path = list(dense)
    n = ctx.manifold.n
    for _ in range(ctx.settings.shortcut_attempts):
        if time.perf_counter() > deadline or len(path) < 3:
            break
        i, j = np.sort(rng.choice(len(path), 2, replace=False))
        if j - i < 2:
            continue
        old = path_length(ctx.robot, np.array(path[i : j + 1])[:, :n])
        if np.linalg.norm(path[j][:n] - path[i][:n]) >= old - 1e-6:
            continue
        seg = ctx.geodesic_checked(path[i], path[j])
        if seg is None or path_length(ctx.robot, seg[:, :n]) >= old - 1e-6:
            continue
        path = path[:i] + list(seg) + path[j + 1 :]
    return np.array(path)


def _clearance_sweeps(ctx: _Context, dense: np.ndarray, deadline: float) -> np.ndarray:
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
    n = ctx.manifold.n
    path = dense.copy()
    for _ in range(ctx.settings.clearance_sweeps):
        moved = 0
        for k in range(1, len(path) - 1):
            if time.perf_counter() > deadline:
                return path
            if not field_.near(path[k][:n]):
                continue
            x = path[k].copy()
            if not step(x):
                continue
            if not ctx.valid(x[:n]):
                continue
            if ctx.refine(path[k - 1], x) == [] and ctx.refine(x, path[k + 1]) == []:
                path[k] = x
                moved += 1
        if not moved:
            break
    return path


__all__ = [
    "plan_constrained",
    "residual_report",
]
