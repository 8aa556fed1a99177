"""A plan's result together with its trajectory: what `planner plan --trajectory` reports."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from planner.planning.result import PlanResult
from planner.trajectory.trajectory import DEFAULT_SAMPLE_DT, Trajectory


@dataclass(frozen=True)
class TimedPlanResult(PlanResult):
    """A `PlanResult` whose path was time-parameterised; `to_dict()` adds `trajectory`."""

    trajectory: Trajectory | None = None
    sample_dt: float = DEFAULT_SAMPLE_DT  # [s] spacing of the points `to_dict()` writes

    @classmethod
    def of(
        cls, result: PlanResult, trajectory: Trajectory, sample_dt: float = DEFAULT_SAMPLE_DT
    ) -> TimedPlanResult:
        """`result` with `trajectory` attached."""
        base = {f.name: getattr(result, f.name) for f in fields(PlanResult)}
        return cls(**base, trajectory=trajectory, sample_dt=sample_dt)

    def to_dict(self) -> dict[str, Any]:
        """`PlanResult.to_dict()` plus `trajectory` (joint names, duration, points)."""
        d = super().to_dict()
        if self.trajectory is not None:
            d["trajectory"] = self.trajectory.to_dict(self.sample_dt)
        return d


__all__ = ["TimedPlanResult"]
