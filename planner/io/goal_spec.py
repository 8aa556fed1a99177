"""Pose goals from a native scene's `goal:` mapping (see docs/pose-goals.md)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from planner.errors import InvalidValue, MissingKey, quote
from planner.io.poses import read_pose
from planner.io.yamlio import check_keys, name, number, numbers
from planner.model.robot import Robot
from planner.planning.goals import TSR_AXES, GoalSet, PoseGoal, TaskGoal, TSRGoal

_POSE_KEYS = {"frame", "xyz", "rpy", "quat", "position_tolerance", "orientation_tolerance"}
_TSR_KEYS = {"frame", "reference", "offset", "bounds"}


def _numbers(v: Any, n: int, where: str) -> list[float]:
    return numbers(v, n, where).tolist()


def _frame(robot: Robot, d: Mapping[str, Any], where: str) -> str:
    if "frame" not in d:
        raise MissingKey("frame", where)
    frame = name(d["frame"], f"{where}.frame")
    robot.frame_id(frame)  # raises FrameNotFound listing the links
    return frame


def _pose_goal(robot: Robot, d: Mapping[str, Any], where: str) -> PoseGoal:
    check_keys(d, _POSE_KEYS, where)
    frame = _frame(robot, d, where)
    if "xyz" not in d:
        raise MissingKey("xyz", where)
    if "rpy" in d and "quat" in d:
        raise InvalidValue(where, "give either rpy or quat, not both")
    position_only = "rpy" not in d and "quat" not in d
    T = read_pose({k: d[k] for k in ("xyz", "rpy", "quat") if k in d}, where)
    ptol = number(d.get("position_tolerance", 1e-3), f"{where}.position_tolerance")
    otol = d.get("orientation_tolerance", np.inf if position_only else 1e-2)
    if otol != np.inf:  # inf: position only, as the default of a goal without rpy/quat
        otol = number(otol, f"{where}.orientation_tolerance")
    return PoseGoal(frame, T, ptol, otol)


def _tsr_goal(robot: Robot, d: Mapping[str, Any], where: str) -> TSRGoal:
    check_keys(d, _TSR_KEYS, where)
    frame = _frame(robot, d, where)
    bounds = np.zeros((6, 2))
    b = d.get("bounds") or {}
    check_keys(b, set(TSR_AXES), f"{where}.bounds")
    for i, axis in enumerate(TSR_AXES):
        if axis in b:
            bounds[i] = _numbers(b[axis], 2, f"{where}.bounds.{axis}")
    return TSRGoal(
        frame,
        read_pose(d.get("reference"), f"{where}.reference"),
        bounds,
        read_pose(d.get("offset"), f"{where}.offset"),
    )


def _one_goal(robot: Robot, d: Any, where: str) -> PoseGoal | TSRGoal:
    if not isinstance(d, Mapping):
        raise InvalidValue(where, f"expected a mapping, got {quote(d)}")
    if "tsr" in d:
        check_keys(d, {"tsr"}, where)
        return _tsr_goal(robot, d["tsr"], f"{where}.tsr")
    return _pose_goal(robot, d, where)


def pose_goal_from_spec(robot: Robot, spec: Mapping[str, Any]) -> TaskGoal:
    """A goal from a native scene's `goal:` mapping (see docs/pose-goals.md)."""
    if "alternatives" in spec:
        check_keys(spec, {"alternatives"}, "goal")
        alts = spec["alternatives"]
        if not isinstance(alts, list) or not alts:
            raise InvalidValue("goal.alternatives", "expected a non-empty list of goals")
        return GoalSet(
            tuple(_one_goal(robot, a, f"goal.alternatives[{i}]") for i, a in enumerate(alts))
        )
    return _one_goal(robot, spec, "goal")


__all__ = ["pose_goal_from_spec"]
