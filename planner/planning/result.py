"""The outcome of a planning request: status, path, times and counts, typed.

Facts that only some requests have are typed sub-records, `None` when they do not apply:
`goal` for pose goals (what the goal sampler found), `constrained` for task-space
constraints (residuals along the path). `to_dict()` flattens everything for JSON.
"""

from __future__ import annotations

import enum
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np


class PlanStatus(enum.Enum):
    """How a planning request ended."""

    SOLVED = "solved"
    TIMEOUT = "timeout"  # no path within the time limit
    INVALID_PATH = "invalid_path"  # a path was found but could not be verified or repaired
    NO_GOAL = "no_goal"  # a pose goal without a collision-free IK solution in time


@dataclass(frozen=True)
class GraphSize:
    """States and motions in the planner's graph (tree or roadmap) when it stopped."""

    states: int = 0
    motions: int = 0


@dataclass(frozen=True)
class GoalConfigurationReport:
    """One sampled goal configuration and its IK family label."""

    q: tuple[float, ...]
    family: str


@dataclass(frozen=True)
class GoalReport:
    """What the goal sampler of a pose goal found, and which goal the path reached."""

    frame: str
    goals_sampled: int
    goals_per_family: dict[str, int]
    ik_attempts: int
    ik_solutions: int
    ik_in_collision: int
    sampling_time: float  # [s]
    goal_configurations: tuple[GoalConfigurationReport, ...] = ()
    family: str | None = None  # of the configuration the path ends at
    alternative: int | None = None  # the goal alternative reached
    position_error: float | None = None  # [m] of the path's end
    orientation_error: float | None = None  # [rad]

    def to_dict(self) -> dict[str, Any]:
        """The JSON keys `plan --json` has always written for pose goals."""
        d: dict[str, Any] = {
            "goal_frame": self.frame,
            "goals_sampled": self.goals_sampled,
            "goals_per_family": dict(self.goals_per_family),
            "ik_attempts": self.ik_attempts,
            "ik_solutions": self.ik_solutions,
            "ik_in_collision": self.ik_in_collision,
            "goal_sampling_time": self.sampling_time,
            "goal_configurations": [
                {"q": list(g.q), "family": g.family} for g in self.goal_configurations
            ],
        }
        if self.family is not None:
            d["goal_family"] = self.family
            d["goal_alternative"] = self.alternative
            d["goal_position_error"] = self.position_error
            d["goal_orientation_error"] = self.orientation_error
        return d


@dataclass(frozen=True)
class ConstraintResidual:
    """The largest residual of one constraint along the returned path."""

    name: str
    max_residual: float
    tolerance: float


@dataclass(frozen=True)
class ConstrainedReport:
    """How a constrained problem was planned and how well the path keeps its constraints."""

    space: str
    projection: str
    delta: float  # [rad] OMPL's geodesic step
    max_residual: float | None = None  # along the path interpolated at 0.005 rad
    constraint_residuals: tuple[ConstraintResidual, ...] = ()
    within_tolerance: bool | None = None
    inserted_midpoints: int = 0
    clearance_queries: int | None = None
    infeasible: bool = False  # unsolved, and `evidence` proves no constrained path exists
    evidence: str = ""  # unsolved: what was found to separate start and goal, or why unsure

    def to_dict(self) -> dict[str, Any]:
        """Flat JSON keys (`space`, `max_residual`, `constraint_residuals`, ...)."""
        d = asdict(self)
        if self.max_residual is None:
            for k in ("max_residual", "constraint_residuals", "within_tolerance"):
                d.pop(k)
        if self.clearance_queries is None:
            d.pop("clearance_queries")
        return d


@dataclass(frozen=True)
class PlanResult:
    """The outcome of `plan()`; `path` is (N, dof), first row the start, last the goal."""

    status: PlanStatus
    planner: str
    joint_names: tuple[str, ...]
    path: np.ndarray
    raw_path: np.ndarray
    planning_time: float  # [s] solve + verification + repair
    simplify_time: float  # [s]
    solve_time: float  # [s] inside OMPL's solve()
    validity_checks: int  # collision checks, planning and simplification
    planning_checks: int  # collision checks up to the verified raw path
    path_length: float  # [rad] L2 in joint space, of `path`
    raw_path_length: float
    planning_step: float  # [m]
    verify_step: float  # [m] certificate tolerance, or the discrete step without one
    repaired_segments: int = 0
    seed: int = 0
    # every segment certified (`MotionCertification`); False: checked at `verify_step`
    certified: bool = False
    message: str = ""
    graph: GraphSize = field(default_factory=GraphSize)
    goal: GoalReport | None = None
    constrained: ConstrainedReport | None = None

    @property
    def solved(self) -> bool:
        """True if a verified path was found."""
        return self.status is PlanStatus.SOLVED

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready summary."""
        d = {
            "solved": self.solved,
            "status": self.status.value,
            "planner": self.planner,
            "planning_time": self.planning_time,
            "simplify_time": self.simplify_time,
            "solve_time": self.solve_time,
            "joint_names": list(self.joint_names),
            "path": self.path.tolist(),
            "path_length": self.path_length,
            "raw_path_length": self.raw_path_length,
            "raw_path_states": len(self.raw_path),
            "validity_checks": self.validity_checks,
            "planning_checks": self.planning_checks,
            "planning_step": self.planning_step,
            "verify_step": self.verify_step,
            "certified": self.certified,
            "repaired_segments": self.repaired_segments,
            "seed": self.seed,
            "message": self.message,
            "graph_states": self.graph.states,
            "graph_motions": self.graph.motions,
        }
        if self.goal is not None:
            d.update(self.goal.to_dict())
        if self.constrained is not None:
            d.update(self.constrained.to_dict())
        return d


__all__ = [
    "ConstrainedReport",
    "ConstraintResidual",
    "GoalConfigurationReport",
    "GoalReport",
    "GraphSize",
    "PlanResult",
    "PlanStatus",
]
