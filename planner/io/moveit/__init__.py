"""MoveIt messages written as YAML: a leaf reader of the messages, and a problem builder."""

from planner.io.moveit.messages import (
    MoveItRequest,
    MoveItScene,
    read_motion_plan_request,
    read_planning_scene,
    read_primitive,
)
from planner.io.moveit.problem import locked_from_request, problem_from_moveit

__all__ = [
    "MoveItRequest",
    "MoveItScene",
    "locked_from_request",
    "problem_from_moveit",
    "read_motion_plan_request",
    "read_planning_scene",
    "read_primitive",
]
