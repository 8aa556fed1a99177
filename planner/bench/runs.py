"""One run of an experiment: its key, its task, its typed record, and the code that executes it.

`execute_run` is what a worker's attempt process does: `plan()` (the same call the
CLI makes), the independent re-check of the path, and the Planner Arena metrics.
"""

from __future__ import annotations

import enum
import os
import resource
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from planner.bench.problems import ProblemLoader, ProblemRef
from planner.bench.spec import RecheckSettings
from planner.collision import CollisionChecker, PairClearance, backend
from planner.errors import InputError, JointLimitViolation, StateInCollision
from planner.model.robot import Robot
from planner.planning import (
    MotionCheckSettings,
    PlanResult,
    PlanSettings,
    PlanStatus,
    Problem,
    recheck_path,
)
from planner.planning.ompl import seed_ompl


@dataclass(frozen=True, order=True)
class RunKey:
    """What identifies a run in the database: problem, planner configuration, seed."""

    problem_set: str
    problem_id: str
    planner: str  # the configuration's label
    seed: int


class Outcome(enum.Enum):
    """How a run ended, with its value in the database's `status` enum (OMPL's first)."""

    SOLVED = ("solved", 6)  # OMPL: Exact solution
    TIMEOUT = ("timeout", 4)  # OMPL: Timeout
    INVALID_START = ("invalid_start", 1)  # OMPL: Invalid start
    INVALID_GOAL = ("invalid_goal", 2)  # OMPL: Invalid goal
    CRASHED = ("crashed", 7)  # OMPL: Crash (the run's process died)
    INVALID_PATH = ("invalid_path", 10)  # a path was found but failed verification
    KILLED = ("killed", 11)  # overran its hard time limit and was killed
    ERROR = ("error", 12)  # an exception inside the run
    INVALID_INPUT = ("invalid_input", 13)  # the problem could not be built or planned as given
    NO_GOAL = ("no_goal", 14)  # a pose goal without a collision-free goal configuration in time

    def __init__(self, label: str, status: int):
        self.label = label
        self.status = status

    @property
    def failed(self) -> bool:
        """True if the run did not reach a planner verdict (crash, kill, error)."""
        return self in (Outcome.CRASHED, Outcome.KILLED, Outcome.ERROR)


# The `enums` table: OMPL's PlannerStatus strings (as its Benchmark writes them) and ours.
STATUS_ENUM = (
    "Unknown status",
    "Invalid start",
    "Invalid goal",
    "Unrecognized goal type",
    "Timeout",
    "Approximate solution",
    "Exact solution",
    "Crash",
    "Abort",
    "Infeasible",
    "Invalid path",
    "Killed at hard time limit",
    "Error",
    "Invalid input",
    "No goal configuration",
)

# The outcome of every verdict `plan()` can return; a test checks that no status is missing.
OUTCOME_OF_STATUS: Mapping[PlanStatus, Outcome] = MappingProxyType(
    {
        PlanStatus.SOLVED: Outcome.SOLVED,
        PlanStatus.TIMEOUT: Outcome.TIMEOUT,
        PlanStatus.INVALID_PATH: Outcome.INVALID_PATH,
        PlanStatus.NO_GOAL: Outcome.NO_GOAL,
    }
)


@dataclass(frozen=True)
class RunTask:
    """Everything a worker needs to execute one run."""

    key: RunKey
    problem: ProblemRef
    settings: PlanSettings
    goal: str
    recheck: RecheckSettings
    hard_limit: float  # [s] wall time of the attempt before it is killed
    clearance: bool = False  # measure the paths' clearance (distance queries)


@dataclass(frozen=True)
class RunRecord:
    """The typed outcome of a run, as stored (times [s], lengths [rad], memory [MB])."""

    key: RunKey
    outcome: Outcome
    message: str = ""
    time: float | None = None  # planning time: solve + verification + repair
    solve_time: float | None = None
    simplify_time: float | None = None
    wall_time: float | None = None  # of the whole attempt, seen by the worker
    memory: float | None = None  # peak resident memory growth of the attempt
    solution_length: float | None = None  # verified path before simplification
    solution_segments: int | None = None
    solution_smoothness: float | None = None
    solution_clearance: float | None = None  # [m] smallest over the path's waypoints
    simplified_length: float | None = None
    simplified_segments: int | None = None
    simplified_smoothness: float | None = None
    simplified_clearance: float | None = None
    path_valid: bool | None = None  # independent re-check of the returned path
    validity_checks: int | None = None
    repaired_segments: int | None = None
    graph_states: int | None = None
    graph_motions: int | None = None
    joint_names: tuple[str, ...] = ()
    path: np.ndarray = field(
        default_factory=lambda: np.zeros((0, 0))
    )  # (N, dof), the returned path
    worker: str = ""  # "host:pid" of the warm worker that ran it

    @property
    def solved(self) -> bool:
        """True if a verified path was found."""
        return self.outcome is Outcome.SOLVED


@dataclass(frozen=True)
class _Planned:
    """What the planning phase of a run hands to the measuring phase."""

    problem: Problem
    checker: CollisionChecker
    result: PlanResult


def worker_id(pid: int | None = None) -> str:
    """The "host:pid" of a worker process (this one by default)."""
    return f"{os.uname().nodename}:{pid or os.getpid()}"


def failed_record(task: RunTask, outcome: Outcome, message: str, **values: Any) -> RunRecord:
    """A record for a run that did not produce a planner result."""
    values.setdefault("worker", worker_id())
    return RunRecord(task.key, outcome, message, **values)


def execute_run(task: RunTask, loader: ProblemLoader) -> RunRecord:
    """Plan the task's problem and measure the result; input errors become records."""
    rss0 = _rss_bytes()
    try:
        planned = _plan(task, loader)
    except (StateInCollision, JointLimitViolation) as e:
        outcome = Outcome.INVALID_GOAL if e.what == "goal" else Outcome.INVALID_START
        return failed_record(task, outcome, str(e))
    except InputError as e:
        return failed_record(task, Outcome.INVALID_INPUT, str(e))
    result = planned.result
    outcome = OUTCOME_OF_STATUS[result.status]
    values = _result_values(result)
    if outcome is Outcome.SOLVED:
        values.update(_path_values(task, planned))
        if task.recheck.enabled:
            values["path_valid"] = _recheck(task, loader, planned)
    values["memory"] = max(0.0, (_peak_rss_bytes() - rss0) / 2**20)
    return RunRecord(task.key, outcome, result.message, worker=worker_id(), **values)


def _plan(task: RunTask, loader: ProblemLoader) -> _Planned:
    """Build (or reuse) the problem and its session, and plan with the run's seed."""
    problem = loader.problem(task.problem, task.goal)
    session = loader.session(task.problem)
    checker = session.checker(task.settings.motion)
    # plan() seeds OMPL after setting up the space, whose default projection (KPIECE,
    # ...) is drawn at random: seed before, so that draw depends on the seed alone too.
    seed_ompl(task.settings.seed)
    return _Planned(problem, checker, session.plan_problem(problem, task.settings))


def _result_values(result: PlanResult) -> dict[str, Any]:
    """The record's fields every planner verdict has."""
    # A planner's graph holds at least the start state: 0 states means none was reported.
    graph = result.graph if result.graph.states else None
    return dict(
        time=result.planning_time,
        solve_time=result.solve_time,
        validity_checks=result.validity_checks,
        repaired_segments=result.repaired_segments,
        graph_states=graph.states if graph else None,
        graph_motions=graph.motions if graph else None,
        joint_names=tuple(result.joint_names),
    )


def _path_values(task: RunTask, planned: _Planned) -> dict[str, Any]:
    """The metrics of a solved run's paths: before and after simplification."""
    robot, result, checker = planned.problem.robot, planned.result, planned.checker
    raw, path = result.raw_path, result.path
    return dict(
        simplify_time=result.simplify_time,
        solution_length=result.raw_path_length,
        solution_segments=len(raw) - 1,
        solution_smoothness=smoothness(robot, raw),
        solution_clearance=_clearance(checker, raw) if task.clearance else None,
        simplified_length=result.path_length,
        simplified_segments=len(path) - 1,
        simplified_smoothness=smoothness(robot, path),
        simplified_clearance=_clearance(checker, path) if task.clearance else None,
        path=path,
    )


def _recheck(task: RunTask, loader: ProblemLoader, planned: _Planned) -> bool:
    """The independent re-check of the returned path, with the spec's backend and step."""
    problem = planned.problem
    checker = loader.checker(task.problem, recheck_motion(task))
    return recheck_path(
        problem.robot, problem.world, planned.result.path, step=task.recheck.step, checker=checker
    ).valid


def recheck_motion(task: RunTask) -> MotionCheckSettings:
    """The motion checks of the independent re-check: the spec's backend, exact alone."""
    return MotionCheckSettings(backend=backend(task.recheck.backend), hierarchy=False)


def smoothness(robot: Robot, path: np.ndarray) -> float:
    """OMPL's `PathGeometric::smoothness()`: sum over waypoints of (2 theta / (a + b))^2.

    theta is the turning angle at a waypoint, a and b the lengths of the segments that
    meet there (joint-space L2). 0 for a straight path.
    """
    if len(path) < 3:
        return 0.0
    diff = robot.space.difference
    seg = [np.linalg.norm(diff(p, q)) for p, q in zip(path[:-1], path[1:], strict=True)]
    s = 0.0
    for i in range(2, len(path)):
        a, b = seg[i - 2], seg[i - 1]
        c = np.linalg.norm(diff(path[i - 2], path[i]))
        if a <= 0 or b <= 0:
            continue
        cos = (a * a + b * b - c * c) / (2.0 * a * b)
        if -1.0 < cos < 1.0:
            k = 2.0 * (np.pi - np.arccos(cos)) / (a + b)
            s += k * k
    return float(s)


def _clearance(checker: CollisionChecker, path: np.ndarray) -> float | None:
    """Smallest distance [m] to anything over the path's waypoints (None without distances)."""
    if not isinstance(checker, PairClearance) or len(path) == 0:
        return None
    return float(min(checker.clearance(q) for q in path))


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _peak_rss_bytes() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
