"""MoveIt messages as YAML: message readers, a problem builder, the `RobotTrajectory` writer."""

from planner.io.moveit.export import robot_trajectory_message, write_robot_trajectory
from planner.io.moveit.messages import (
    MoveItRequest,
    MoveItScene,
    read_motion_plan_request,
    read_planning_scene,
    read_primitive,
)
from planner.io.moveit.problem import (
    locked_from_request,
    planner_from_id,
    problem_from_moveit,
    request_settings,
    robot_for_request,
)

__all__ = [
    "MoveItRequest",
    "MoveItScene",
    "locked_from_request",
    "planner_from_id",
    "problem_from_moveit",
    "read_motion_plan_request",
    "read_planning_scene",
    "read_primitive",
    "request_settings",
    "robot_for_request",
    "robot_trajectory_message",
    "write_robot_trajectory",
]
