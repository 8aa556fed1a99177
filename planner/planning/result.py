"""The outcome of a planning request: status, path, times and counts, typed."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any

import numpy as np


class PlanStatus(enum.Enum):
    """How a planning request ended."""

    SOLVED = "solved"
    TIMEOUT = "timeout"  # no path within the time limit
    INVALID_PATH = "invalid_path"  # a path was found but could not be verified or repaired
    NO_GOAL = "no_goal"  # a pose goal without a collision-free IK solution in time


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
    verify_step: float  # [m]
    repaired_segments: int = 0
    seed: int = 0
    message: str = ""
    extras: dict[str, Any] = field(default_factory=dict)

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
            "repaired_segments": self.repaired_segments,
            "seed": self.seed,
            "message": self.message,
        }
        d.update(self.extras)
        return d
