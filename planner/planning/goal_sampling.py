"""Goal sampling for pose goals: collision-free IK solutions across the arm's solution families.

A single IK solution as the goal often lies in collision or behind a wall of obstacles
while another family of the same pose is an easy reach. The sampler solves IK from
random seeds (and, for TSRs, random poses inside the region), keeps the solutions that
are within limits and collision-free (one that collides is first pushed in the null
space of the task away from joint limits and obstacles), and labels each kept one with
its family. The planner gets the first goals before it starts and more while it runs:
the compiled RRT-Connect as roots of its goal tree, restart by restart
(`planner.planning.joint_space`), OMPL's planners through a sampled goal region
(`planner.planning.ompl.goals.SampledGoalRegion`).

Family label (`planner.kinematics.families`): two solutions of one target pose are in the same
family if a self-motion within the joint limits and away from singularities joins
them. The first solution of a family has its self-motion arc traced (a few ms, and only
once a later solution needs comparing with it); a later solution near that arc, and
joined to it by a null-space walk, is in that family, any other starts a new one. A TSR
goal aims each attempt at another pose, so there the label is the branch: the signs of
the shoulder, elbow and wrist joints (q2, q4, q6 of a 7-joint arm), which no self-motion
changes. Labels read "<family>:<signs>", prefixed by the alternative ("alt1:...") when a
goal has several.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field, replace

import numpy as np

from planner.collision import CollisionChecker
from planner.collision.distance import ClearanceQuery
from planner.errors import GoalUnreachable, InvalidValue
from planner.kinematics.families import FamilyIndex, FamilySampler, FamilySettings, branch_joints
from planner.kinematics.ik import IkSettings, IkSolver, as_target
from planner.kinematics.nullspace import (
    ClearanceObjective,
    JointLimitObjective,
    NullSpaceSettings,
    Objective,
    WeightedSum,
    null_space_ascent,
)
from planner.kinematics.workspace import workspace_reach
from planner.model.robot import Robot
from planner.planning.goals import GoalSet, PoseGoal, TaskGoal, TSRGoal, goal_alternatives
from planner.planning.result import GoalConfigurationReport, GoalReport


@dataclass(frozen=True)
class GoalSamplingSettings:
    """Knobs of the goal sampler."""

    initial_attempts: int = 1  # IK attempts before planning starts, once a goal is in
    families_wanted: int = 4  # sampling stops once this many families have a goal
    initial_goals: int = 4  # the initial phase stops at this many goals
    background_period: int = 40  # while planning: one IK attempt per this many motion checks
    stale_attempts: int = 24  # sampling also stops after this many attempts without a new goal
    # IK attempts in all; None: without a goal, attempts go on until the planning time
    # limit. A count ends sampling after the same work on every machine, loaded or not.
    max_attempts: int | None = None
    max_goals: int = 40  # no more goals than this in all
    goals_per_family: int = 4  # new solutions of a family already this full are dropped
    min_separation: float = 0.1  # [rad] a solution this close to a kept goal is dropped
    # push a colliding solution in the null space toward clearance; a collision-free one is
    # kept as it is (on the MBM Fetch the push cost more planning time than it saved)
    push: bool = True
    push_steps: int = 5  # null-space steps per goal (each a clearance query and a correction)
    # the compiled RRT-Connect plans in runs (`joint_space._solve_compiled_sampled`): the
    # first ends after this many checks, each next one doubles and first samples more goals
    run_checks: int = 10_000
    restart_attempts: int = 8
    # one attempt ends on its iteration count, not on time: sampling is deterministic
    ik: IkSettings = field(default_factory=lambda: IkSettings(time_budget=0.05, restarts=False))


@dataclass(frozen=True)
class GoalConfiguration:
    """One sampled goal configuration."""

    q: np.ndarray  # (dof,)
    family: tuple[int, ...]  # (alternative, family index, branch-joint signs...)
    alternative: int


@dataclass
class GoalSamplingStats:
    """What the sampler tried and why solutions were dropped."""

    attempts: int = 0
    ik_solved: int = 0
    in_collision: int = 0
    colliding_links: Counter = field(default_factory=Counter)
    duplicates: int = 0
    best_distance: float = np.inf  # [m] closest any IK attempt came to a target pose
    time: float = 0.0  # [s] spent sampling


class GoalSampler:
    """Samples collision-free goal configurations for a pose goal, labelled by family."""

    def __init__(
        self,
        robot: Robot,
        checker: CollisionChecker,
        goal: TaskGoal,
        settings: GoalSamplingSettings | None = None,
        *,
        seed: int = 0,
    ):
        self.robot = robot
        self.checker = checker
        self.goal = goal
        self.settings = settings or GoalSamplingSettings()
        self.alternatives = goal_alternatives(goal)
        frame = self.alternatives[0].frame
        ik = self.settings.ik
        if all(isinstance(a, PoseGoal) and a.position_only for a in self.alternatives):
            ik = replace(ik, position_only=True)
        tol = min(_tolerance(a) for a in self.alternatives)
        ik = replace(ik, tolerance=min(ik.tolerance, tol), seed=seed)
        self.solver = IkSolver(robot, frame, ik)
        self.frame_id = self.solver.frame_id
        tracer = FamilySampler(robot, frame, FamilySettings(samples=1, push=False, ik=ik))
        self._families = {
            k: FamilyIndex(tracer, as_target(a.pose, position_only=ik.position_only), lazy=True)
            for k, a in enumerate(self.alternatives)
            if isinstance(a, PoseGoal)
        }
        self.rng = np.random.default_rng(seed)
        self.goals: list[GoalConfiguration] = []
        self.stats = GoalSamplingStats()
        self._branch = branch_joints(robot)  # the same joints `planner.kinematics.families` reports
        objective: Objective = JointLimitObjective(robot)
        if checker.world.obstacles:
            clearance = ClearanceObjective(robot, ClearanceQuery(robot, checker.world))
            objective = WeightedSum([(1.0, objective), (1.0, clearance)])
        self._objective = objective
        self._seeds: list[np.ndarray] = [robot.space.neutral()]
        self._stale = 0  # attempts since the last new goal
        self.origin: np.ndarray | None = None  # goals nearest to it are handed out first

    def seed_first(self, q: np.ndarray) -> None:
        """Try `q` (the start configuration) as the next IK seed; goals near it come first."""
        self._seeds.insert(0, np.array(q, dtype=float))
        self.origin = np.array(q, dtype=float)

    def next_goal(self, given: set[int]) -> int | None:
        """Index of the goal to hand out next: the one nearest the start not yet given."""
        best, best_d = None, np.inf
        for i, g in enumerate(self.goals):
            if i in given:
                continue
            if self.origin is None:
                return i
            d = float(np.linalg.norm(self.robot.space.difference(self.origin, g.q)))
            if d < best_d:
                best, best_d = i, d
        return best

    # -- one attempt -------------------------------------------------------------------

    def _signs(self, q: np.ndarray) -> tuple[int, ...]:
        return tuple(1 if q[j] >= 0 else -1 for j in self._branch)

    def family_of(self, q: np.ndarray, alternative: int) -> tuple[int, ...]:
        """The family label of a solution: (alternative, family index or -1, branch signs...)."""
        families = self._families.get(alternative)
        index = families.assign(q) if families is not None else -1
        return (alternative, index) + self._signs(q)

    def _full(self, family: tuple[int, ...]) -> bool:
        return sum(g.family == family for g in self.goals) >= self.settings.goals_per_family

    def attempt(self) -> GoalConfiguration | None:
        """One IK attempt from a random seed; returns the new goal or None."""
        t0 = time.perf_counter()
        try:
            return self._attempt()
        finally:
            self.stats.time += time.perf_counter() - t0

    def _attempt(self) -> GoalConfiguration | None:
        s = self.settings
        if len(self.goals) >= s.max_goals:
            return None
        self.stats.attempts += 1
        self._stale += 1
        k = int(self.rng.integers(len(self.alternatives)))
        alt = self.alternatives[k]
        T = alt.sample_pose(self.rng)
        if self._seeds:
            seed = self._seeds.pop(0)  # the start first (a goal near it is easy to reach)
        else:
            seed = self.robot.space.random_configuration(self.rng)
        res = self.solver.solve(T, seed, rng=self.rng)
        self.stats.best_distance = min(self.stats.best_distance, res.position_error)
        if not res.solved or not self.robot.space.within_limits(res.q):
            return None
        self.stats.ik_solved += 1
        q = res.q
        if self._near_kept(q):
            self.stats.duplicates += 1
            return None
        valid = self.checker.is_valid(q)
        if s.push and not valid:
            # a self-motion within limits: the family stays (its branch signs too)
            pushed = null_space_ascent(
                self.solver, T, q, self._objective, NullSpaceSettings(steps=s.push_steps)
            ).q
            if self.robot.space.within_limits(pushed) and self._signs(pushed) == self._signs(q):
                q = pushed
                valid = self.checker.is_valid(q)
        if not valid:
            self.stats.in_collision += 1
            for a, b in self.checker.colliding_pairs(q):
                self.stats.colliding_links[f"{a} <-> {b}"] += 1
            return None
        # labelled once collision-free: the family walk costs more than the collision check
        family = self.family_of(q, k)
        if self._full(family):
            self.stats.duplicates += 1
            return None
        g = GoalConfiguration(q, family, k)
        self.goals.append(g)
        self._stale = 0
        return g

    def _near_kept(self, q: np.ndarray) -> bool:
        return any(
            np.linalg.norm(self.robot.space.difference(g.q, q)) < self.settings.min_separation
            for g in self.goals
        )

    # -- phases ------------------------------------------------------------------------

    def families(self) -> Counter:
        """Goals kept per family."""
        return Counter(g.family for g in self.goals)

    def enough(self) -> bool:
        """True once enough families (or goals) are in, or the attempts are spent: stop."""
        s = self.settings
        return (
            len(self.families()) >= s.families_wanted
            or len(self.goals) >= s.max_goals
            or (bool(self.goals) and self._stale >= s.stale_attempts)
            or (s.max_attempts is not None and self.stats.attempts >= s.max_attempts)
        )

    def initial(self, deadline: float | None = None) -> list[GoalConfiguration]:
        """Sample before planning: `initial_attempts` attempts once a goal is in.

        Without any goal, sampling goes on until `deadline` (the planning time limit) or
        `max_attempts`. The count, not the clock, ends the phase once a goal is in, so a
        seed gives the same goals.
        """
        s = self.settings
        attempts = 0
        while not self.enough() and len(self.goals) < s.initial_goals:
            if self.goals:
                if attempts >= s.initial_attempts:
                    break
            elif deadline is not None and time.perf_counter() >= deadline:
                break
            elif deadline is None and attempts >= 10 * s.initial_attempts:
                break
            self.attempt()
            attempts += 1
        return list(self.goals)

    def report(self, q_end: np.ndarray | None) -> GoalReport:
        """What was sampled (families, attempts), and which goal `q_end` reached (if given)."""
        n_alt = len(self.alternatives)
        report = GoalReport(
            frame=self.alternatives[0].frame,
            goals_sampled=len(self.goals),
            goals_per_family={_label(f, n_alt): n for f, n in sorted(self.families().items())},
            ik_attempts=self.stats.attempts,
            ik_solutions=self.stats.ik_solved,
            ik_in_collision=self.stats.in_collision,
            sampling_time=self.stats.time,
            goal_configurations=tuple(
                GoalConfigurationReport(tuple(g.q.tolist()), _label(g.family, n_alt))
                for g in self.goals
            ),
        )
        if q_end is None:
            return report
        T = self.solver.kin.frame_pose(q_end, self.frame_id)
        k = int(np.argmin([a.distance(T) for a in self.alternatives]))
        alt = self.alternatives[k]
        errors = alt.errors(T) if isinstance(alt, PoseGoal) else (alt.distance(T), 0.0)
        reached = self.nearest_goal(q_end)
        if reached is not None and np.allclose(reached.q, q_end, atol=1e-9):
            family = _label(reached.family, n_alt)
        else:  # a planner that stopped anywhere inside the goal region
            family = _label(self.family_of(q_end, k), n_alt)
        return replace(
            report,
            family=family,
            alternative=k,
            position_error=float(errors[0]),
            orientation_error=float(errors[1]),
        )

    def satisfied_by(self, q: np.ndarray) -> float:
        """Distance of `q`'s frame pose outside the goal (0 inside any alternative)."""
        T = self.solver.kin.frame_pose(q, self.frame_id)
        return min(a.distance(T) for a in self.alternatives)

    def nearest_goal(self, q: np.ndarray) -> GoalConfiguration | None:
        """The kept goal closest to `q` in joint space."""
        if not self.goals:
            return None
        d = [np.linalg.norm(self.robot.space.difference(g.q, q)) for g in self.goals]
        return self.goals[int(np.argmin(d))]


def _tolerance(goal) -> float:
    """The IK tolerance a goal needs (its position tolerance, or a TSR's 1 mm)."""
    if isinstance(goal, PoseGoal):
        tol = goal.position_tolerance
        if not goal.position_only:
            tol = min(tol, goal.orientation_tolerance)
        return max(0.5 * tol, 1e-7)
    return 1e-4


def _label(family: tuple[int, ...], alternatives: int = 1) -> str:
    """A family label as text: '0:+-+' (family 0, signs of q2 q4 q6), 'alt1:0:+-+', '+-+' (TSR)."""
    alternative, index, signs = family[0], family[1], family[2:]
    text = "".join("+" if v > 0 else "-" for v in signs) or "any"
    if index >= 0:
        text = f"{index}:{text}"
    return text if alternatives == 1 else f"alt{alternative}:{text}"


def make_goal_sampler(
    problem, checker: CollisionChecker, settings=None, *, seed: int = 0
) -> GoalSampler:
    """A goal sampler for a problem's pose goal; raise `GoalUnreachable` outside the workspace."""
    goal = problem.goal
    if not isinstance(goal, PoseGoal | TSRGoal | GoalSet):
        raise InvalidValue("goal", f"{type(goal).__name__} is not a pose goal")
    robot = problem.robot
    sampler = GoalSampler(robot, checker, goal, settings, seed=seed)
    sampler.seed_first(problem.start)
    origin, reach = workspace_reach(robot, sampler.frame_id)
    gaps = []
    for a in sampler.alternatives:
        centre = a.pose[:3, 3] if isinstance(a, PoseGoal) else (a.T_world_w @ a.T_w_e)[:3, 3]
        slack = (
            a.position_tolerance if isinstance(a, PoseGoal) else float(np.abs(a.bounds[:3]).max())
        )
        gaps.append(float(np.linalg.norm(centre - origin)) - reach - slack)
    if min(gaps) > 0:
        raise GoalUnreachable(sampler.alternatives[0].frame, min(gaps), reach)
    return sampler
