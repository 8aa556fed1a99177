"""MoveIt messages out: a `Trajectory` as a `moveit_msgs/RobotTrajectory` written as YAML.

The message holds a `trajectory_msgs/JointTrajectory` (`joint_trajectory`) with one point
every `sample_dt` seconds: positions, velocities, accelerations, an empty `effort` and
`time_from_start: {sec, nanosec}` (ROS 2 `builtin_interfaces/Duration`), and an empty
`multi_dof_joint_trajectory`. A ROS user can load it and send it to a
`FollowJointTrajectory` controller.
"""

from __future__ import annotations

import math
import os
from typing import Any

from planner.io.yamlio import dump_yaml
from planner.trajectory.trajectory import DEFAULT_SAMPLE_DT, Trajectory


def duration_message(t: float) -> dict[str, int]:
    """`builtin_interfaces/Duration` of `t` [s] >= 0: whole seconds and nanoseconds."""
    ns = int(round(t * 1e9))
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _header(frame_id: str) -> dict[str, Any]:
    """A `std_msgs/Header` with a zero stamp."""
    return {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": frame_id}


def robot_trajectory_message(
    trajectory: Trajectory, *, sample_dt: float = DEFAULT_SAMPLE_DT, frame_id: str = ""
) -> dict[str, Any]:
    """The `moveit_msgs/RobotTrajectory` of `trajectory` as a mapping of message fields."""
    d = trajectory.to_dict(sample_dt)
    points = [
        {
            "positions": p["positions"],
            "velocities": p["velocities"],
            "accelerations": p["accelerations"],
            "effort": [],
            "time_from_start": duration_message(p["time_from_start"]),
        }
        for p in d["points"]
    ]
    return {
        "joint_trajectory": {
            "header": _header(frame_id),
            "joint_names": list(trajectory.joint_names),
            "points": points,
        },
        "multi_dof_joint_trajectory": {
            "header": _header(frame_id),
            "joint_names": [],
            "points": [],
        },
    }


def write_robot_trajectory(
    path: str | os.PathLike,
    trajectory: Trajectory,
    *,
    sample_dt: float = DEFAULT_SAMPLE_DT,
    frame_id: str = "",
) -> None:
    """Write `robot_trajectory_message` as YAML to `path` (creating folders)."""
    msg = robot_trajectory_message(trajectory, sample_dt=sample_dt, frame_id=frame_id)
    path = os.fspath(path)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write("# moveit_msgs/RobotTrajectory written by planner (docs/trajectories.md)\n")
        dump_yaml(msg, f, sort_keys=False, default_flow_style=None, width=math.inf)


__all__ = ["duration_message", "robot_trajectory_message", "write_robot_trajectory"]
