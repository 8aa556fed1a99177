"""Paths to play: read from results (`PlanResult`, `planner plan --json` files, arrays), resampled.

A result is read through documented attributes or keys (`path`, `joint_names`,
`goal_configurations`), so a mapping, a `PlanResult` or any object with them will do.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.errors import InvalidValue, ResultFileError
from planner.model.robot import Robot
from planner.planning.result import GoalReport, PlanResult
from planner.trajectory.result import TimedPlanResult
from planner.trajectory.trajectory import Trajectory


def load_result_file(path: str | os.PathLike) -> dict[str, Any]:
    """Read a `planner plan --json` file: a mapping with `path` (N, dof) and `joint_names`."""
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except FileNotFoundError:
        raise ResultFileError(path, "file not found") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ResultFileError(path, f"not a JSON result file ({e})") from None
    if not isinstance(data, Mapping) or "path" not in data:
        raise ResultFileError(
            path, "expected a JSON object with a 'path' (as `planner plan --json` writes)"
        )
    return dict(data)


# what the viewer reads a path from: a plan's typed result, a `planner plan --json` mapping,
# or the path itself
Result = PlanResult | Mapping | np.ndarray | list | tuple | None


def _path_and_names(result: Result) -> tuple[Any, Any]:
    """(path, joint names or None) of a result, by its type."""
    if isinstance(result, PlanResult):
        return result.path, result.joint_names
    if isinstance(result, Mapping):
        return result.get("path"), result.get("joint_names")
    if isinstance(result, np.ndarray | list | tuple):
        return result, None
    raise InvalidValue(
        "result",
        "expected a PlanResult, a result mapping (`planner plan --json`) or a path array, "
        f"got {type(result).__name__}",
    )


def path_from_result(result: Result, robot: Robot) -> np.ndarray | None:
    """The path (N, dof) of a `PlanResult`, a result mapping (`planner plan --json`) or an array.

    Columns are reordered to the robot's joint order when the result names its joints;
    None for an empty path (no solution).
    """
    if result is None:
        return None
    path, names = _path_and_names(result)
    if path is None:
        raise InvalidValue("result", "has no path")
    try:
        path = np.array(path, dtype=float)
    except (TypeError, ValueError):
        raise InvalidValue("result path", "not a list of configurations (numbers)") from None
    if path.size == 0:
        return None
    if path.ndim != 2:
        raise InvalidValue("result path", f"expected shape (N, {robot.dof}), got {path.shape}")
    if names is not None:
        path = _to_robot_order(path, [str(n) for n in names], robot)
    if path.shape[1] != robot.dof:
        names = ", ".join(robot.joint_names)
        raise InvalidValue(
            "result path", f"expected {robot.dof} columns ({names}), got {path.shape[1]}"
        )
    if not np.all(np.isfinite(path)):
        raise InvalidValue("result path", "holds non-finite values")
    return path


def _to_robot_order(path: np.ndarray, names: list[str], robot: Robot) -> np.ndarray:
    """The columns of `path` (N, len(names)), named `names`, in the robot's joint order."""
    if len(names) != path.shape[1]:
        raise InvalidValue("result", f"{len(names)} joint names for {path.shape[1]} columns")
    if names == robot.joint_names:
        return path
    missing = sorted(set(robot.joint_names) - set(names))
    if missing:
        raise InvalidValue("result", f"path lacks joint(s) {', '.join(missing)}")
    return path[:, [names.index(n) for n in robot.joint_names]]


def result_goal_configurations(
    result: Result | GoalReport | Trajectory,
) -> list[tuple[str, np.ndarray]]:
    """(label, q) of the goal configurations a result reports, one per IK family.

    From a `PlanResult`'s goal report (`plan()` fills it for pose goals), a `GoalReport`,
    or the `goal_configurations` of a result mapping (`planner plan --json`: entries
    `{"q": (dof,), "family": label}` or plain configurations). The first configuration of
    each family is kept.
    """
    entries: list[tuple[str, Any]] = []
    if isinstance(result, PlanResult):
        result = result.goal
    if isinstance(result, GoalReport):
        entries = [(g.family, g.q) for g in result.goal_configurations]
    elif isinstance(result, Mapping):
        for k, entry in enumerate(result.get("goal_configurations") or ()):
            if isinstance(entry, Mapping):
                entries.append((str(entry.get("family", k)), entry.get("q")))
            else:
                entries.append((str(k), entry))
    out: dict[str, np.ndarray] = {}
    for label, q in entries:
        if q is not None and label not in out:
            out[label] = np.asarray(q, dtype=float).reshape(-1)
    return list(out.items())


def path_length(robot: Robot, path: np.ndarray) -> float:
    """Joint-space length [rad] of a path (N, dof) (continuous joints the shorter way)."""
    return float(np.linalg.norm(robot.space.difference(path[:-1], path[1:]), axis=1).sum())


def sample_path(robot: Robot, path: np.ndarray, count: int) -> np.ndarray:
    """`count` configurations (count, dof) evenly spaced in joint-space arc length along `path`."""
    if len(path) == 1:
        return np.repeat(path, count, axis=0)
    seg = robot.space.difference(path[:-1], path[1:])
    lengths = np.linalg.norm(seg, axis=1)
    knots = np.r_[0.0, np.cumsum(lengths)]
    s = np.linspace(0.0, knots[-1], count)
    i = np.clip(np.searchsorted(knots, s, side="right") - 1, 0, len(path) - 2)
    frac = (s - knots[i]) / np.where(lengths[i] > 0, lengths[i], 1.0)
    return robot.space.wrap(path[i] + np.clip(frac, 0.0, 1.0)[:, None] * seg[i])


@dataclass(frozen=True)
class TimedSamples:
    """A trajectory as samples: times (K,) [s], positions and velocities (K, dof)."""

    joint_names: tuple[str, ...]
    time: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    max_velocity: np.ndarray | None = None  # (dof,) the limits, when the trajectory names them

    @property
    def duration(self) -> float:
        """[s] of the last sample."""
        return float(self.time[-1])

    def positions_at(self, t: np.ndarray) -> np.ndarray:
        """Positions (len(t), dof) at times `t`, linear between samples."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        return np.column_stack(
            [np.interp(t, self.time, self.positions[:, j]) for j in range(self.positions.shape[1])]
        )

    def in_order(self, robot: Robot) -> TimedSamples:
        """The same samples with columns in the robot's joint order."""
        names = list(self.joint_names)
        if names == robot.joint_names:
            return self
        cols = (
            [names.index(n) for n in robot.joint_names]
            if set(robot.joint_names) <= set(names)
            else None
        )
        if cols is None:
            raise InvalidValue(
                "result trajectory", f"names joints {names}, not {robot.joint_names}"
            )
        mv = None if self.max_velocity is None else self.max_velocity[cols]
        return TimedSamples(
            tuple(robot.joint_names),
            self.time,
            self.positions[:, cols],
            self.velocities[:, cols],
            mv,
        )


def timed_samples(
    result: Result | Trajectory | TimedPlanResult, *, dt: float = 0.01
) -> TimedSamples | None:
    """The trajectory of a result as samples, or None if it has none.

    Reads a `Trajectory` (sampled every `dt` [s]), a `TimedPlanResult`'s, or a mapping's
    `trajectory` key (`planner plan --json`).
    """
    traj: Any = result.get("trajectory") if isinstance(result, Mapping) else result
    if isinstance(traj, TimedPlanResult):
        traj = traj.trajectory
    if isinstance(traj, Trajectory):
        s = traj.sample(traj.times(dt))
        return TimedSamples(
            traj.joint_names, s.time, s.positions, s.velocities, traj.limits.velocity.copy()
        )
    if not isinstance(traj, Mapping):
        return None
    try:
        points = traj["points"]
        t = np.array([p["time_from_start"] for p in points], dtype=float)
        q = np.array([p["positions"] for p in points], dtype=float)
        v = np.array([p["velocities"] for p in points], dtype=float)
        names = tuple(str(n) for n in traj["joint_names"])
        limits = traj.get("limits") or {}
        mv = np.array(limits["max_velocity"], dtype=float) if "max_velocity" in limits else None
    except (KeyError, TypeError, ValueError):
        raise InvalidValue(
            "result trajectory",
            "expected joint_names and points with time_from_start, positions and velocities",
        ) from None
    if (
        len(t) == 0
        or q.shape != v.shape
        or q.shape != (len(t), len(names))
        or np.any(np.diff(t) < 0)
    ):
        raise InvalidValue("result trajectory", f"malformed points (positions {q.shape})")
    return TimedSamples(names, t, q, v, mv)


__all__ = [
    "TimedSamples",
    "timed_samples",
    "load_result_file",
    "path_from_result",
    "path_length",
    "result_goal_configurations",
    "sample_path",
]
