"""A timed trajectory: a blended path and a time law, sampled at any time.

`q(t) = P(s(t))`, `dq/dt = P'(s) ds/dt`, `d2q/dt2 = P'(s) d2s/dt2 + P''(s) (ds/dt)^2`,
with `P` the blended path (`planner.trajectory.path`) and `s(t)` its time law
(`planner.trajectory.timing`); both are exact, so samples are exact at any time.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.errors import InvalidValue
from planner.trajectory.limits import Limits
from planner.trajectory.path import BlendedPath
from planner.trajectory.timing import TimeLaw

DEFAULT_SAMPLE_DT = 0.01  # [s] spacing of the points `to_dict` writes


@dataclass(frozen=True)
class TrajectorySamples:
    """States of a trajectory at given times; arrays are (K, dof), `time` (K,)."""

    time: np.ndarray  # [s] from the start
    positions: np.ndarray  # [rad] or [m]
    velocities: np.ndarray  # [rad/s] or [m/s]
    accelerations: np.ndarray  # [rad/s^2] or [m/s^2]


@dataclass(frozen=True)
class CertificationReport:
    """How the blends were certified: arcs kept, tightened, replaced by stops; queries made."""

    certified: bool  # every arc certified (straight pieces lie on certified segments)
    arcs: int  # blends in the final path
    tightened: int  # blends certified only after their deviation was reduced
    stops: int  # interior waypoints where the path stops (no certified blend, or asked)
    queries: int  # collision (margin) queries the certification took
    max_deviation: float  # [rad] largest distance of a blend from its corner


@dataclass(frozen=True)
class Trajectory:
    """Positions, velocities and accelerations over time, within `limits`, at rest at both ends.

    `sample(t)` evaluates it at any times; `resample(dt)` on a regular grid that ends
    exactly at `duration`.
    """

    joint_names: tuple[str, ...]
    path: BlendedPath
    law: TimeLaw
    limits: Limits
    method: str  # "time-optimal" or "jerk-limited"
    certification: CertificationReport
    computation_time: float = 0.0  # [s]

    @property
    def duration(self) -> float:
        """[s] from the start to the goal."""
        return self.law.duration

    @property
    def dof(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    def sample(self, t: float | np.ndarray) -> TrajectorySamples:
        """The states at times `t` [s] (clamped to [0, duration])."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if not np.all(np.isfinite(t)):
            raise InvalidValue("sample times", "must be finite")
        s, sd, sdd, _ = self.law.evaluate(t)
        q, dq, ddq = self.path.evaluate(s)
        return TrajectorySamples(
            np.clip(t, 0.0, self.duration),
            q,
            dq * sd[:, None],
            dq * sdd[:, None] + ddq * (sd * sd)[:, None],
        )

    def jerk(self, t: float | np.ndarray) -> np.ndarray:
        """Joint jerk (K, dof) at times `t` within phases (steps of acceleration not counted).

        On a line `u d3s/dt3`; on an arc run at constant speed `w`, `-q'(s) w^3 / r^2`.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s, sd, sdd, sddd = self.law.evaluate(t)
        _, dq, ddq = self.path.evaluate(s)
        curv2 = np.einsum("ij,ij->i", ddq, ddq)  # 1 / r^2 on arcs, 0 on lines
        return dq * (sddd - curv2 * sd**3)[:, None] + 3 * ddq * (sd * sdd)[:, None]

    def times(self, dt: float) -> np.ndarray:
        """0, dt, 2 dt, ... and `duration` itself as the last time."""
        if not (np.isfinite(dt) and dt > 0):
            raise InvalidValue("sample_dt", f"must be a positive number of seconds, got {dt}")
        n = int(np.floor(self.duration / dt + 1e-9))
        t = np.arange(n + 1) * dt
        if self.duration - t[-1] > 1e-9:
            t = np.r_[t, self.duration]
        else:
            t[-1] = self.duration
        return t

    def resample(self, dt: float) -> TrajectorySamples:
        """States every `dt` [s], first at rest at the start, last at rest at the goal."""
        return self.sample(self.times(dt))

    def to_dict(self, sample_dt: float = DEFAULT_SAMPLE_DT) -> dict[str, Any]:
        """The JSON `trajectory`: joint names, duration, points every `sample_dt` [s]."""
        smp = self.resample(sample_dt)
        points = [
            {
                "time_from_start": float(t),
                "positions": q.tolist(),
                "velocities": v.tolist(),
                "accelerations": a.tolist(),
            }
            for t, q, v, a in zip(
                smp.time, smp.positions, smp.velocities, smp.accelerations, strict=True
            )
        ]
        for point, q in (
            (points[0], self.path.waypoints[0]),
            (points[-1], self.path.waypoints[-1]),
        ):
            point["positions"] = q.tolist()  # exactly the start and the goal, at rest
            point["velocities"] = [0.0] * self.dof
            point["accelerations"] = [0.0] * self.dof
        c = self.certification
        return {
            "joint_names": list(self.joint_names),
            "duration": self.duration,
            "method": self.method,
            "sample_dt": float(sample_dt),
            "certified": c.certified,
            "blends": c.arcs,
            "stops": c.stops,
            "max_deviation": c.max_deviation,
            "computation_time": self.computation_time,
            "limits": {
                "max_velocity": self.limits.velocity.tolist(),
                "max_acceleration": self.limits.acceleration.tolist(),
                "max_jerk": self.limits.jerk.tolist(),
                "velocity_scaling": self.limits.velocity_scaling,
                "acceleration_scaling": self.limits.acceleration_scaling,
            },
            "points": points,
        }


__all__ = [
    "DEFAULT_SAMPLE_DT",
    "CertificationReport",
    "Trajectory",
    "TrajectorySamples",
]
