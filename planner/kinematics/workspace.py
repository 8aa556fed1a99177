"""The workspace of a frame: a ball around the first joint that contains every pose it reaches.

The bound is analytic and conservative: the distance from the first planning joint's
origin to the frame can never exceed the sum of the link offsets along the chain (plus
the travel of prismatic joints). A pose outside the ball is unreachable for certain; a
pose inside may still be out of reach (IK then says so).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from planner.errors import GoalUnreachable
from planner.model.robot import Robot


def workspace_reach(robot: Robot, frame_id: int) -> tuple[np.ndarray, float]:
    """(origin (3,), radius [m]): the frame stays within `radius` of the first joint's origin.

    The first planning joint's parent is fixed to the base at every configuration of the
    group, so the origin is the same for all of them.
    """
    model = robot.model
    first = model.getJointId(robot.joints[0].name)
    data = model.createData()
    pin.framesForwardKinematics(model, data, robot.space.q_pin(robot.space.neutral()))
    origin = (data.oMi[model.parents[first]] * model.jointPlacements[first]).translation.copy()
    travel = {
        model.getJointId(j.name): max(abs(j.lower), abs(j.upper))
        for j in robot.joints
        if j.kind == "prismatic"
    }
    frame = model.frames[frame_id]
    reach = float(np.linalg.norm(frame.placement.translation))
    joint = frame.parentJoint
    while joint != first:
        if joint == 0:  # the frame does not move with the first joint: no bound from it
            return origin, float("inf")
        reach += travel.get(joint, 0.0) + float(
            np.linalg.norm(model.jointPlacements[joint].translation)
        )
        joint = model.parents[joint]
    return origin, reach + travel.get(first, 0.0)


def check_reachable(robot: Robot, frame: str, position: np.ndarray, slack: float = 0.0) -> None:
    """Raise `GoalUnreachable` if `frame` can never be within `slack` [m] of `position` (3,).

    Cheap and certain (the ball of `workspace_reach`): a solver asked for such a pose
    would search until its time budget is spent.
    """
    origin, reach = workspace_reach(robot, robot.frame_id(frame))
    gap = float(np.linalg.norm(np.asarray(position, dtype=float) - origin)) - reach - slack
    if gap > 0:
        raise GoalUnreachable(frame, gap, reach)


__all__ = ["check_reachable", "workspace_reach"]
