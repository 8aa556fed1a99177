"""A planning problem from MoveIt messages: start state, joint or pose goal, path constraints."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from planner.errors import InvalidValue
from planner.io.moveit.constraints import constraints_from_moveit
from planner.io.moveit.messages import MoveItRequest, MoveItScene
from planner.io.poses import read_ros_pose
from planner.model.robot import Robot
from planner.model.spatial import pose_from_xyz_quat
from planner.planning.goals import GoalSet, PoseGoal, TaskGoal
from planner.planning.problem import JointGoal, Problem


def locked_from_request(request: MoveItRequest) -> dict[str, float]:
    """Every joint value of the request's start state (the robot locks those outside the group)."""
    return {n: float(v) for n, v in zip(request.start_names, request.start_positions, strict=True)}


def problem_from_moveit(robot, scene: MoveItScene, request: MoveItRequest, name: str = ""):
    """A `Problem` from a read scene and request, for a robot built for the request's group.

    The start state is the request's (MoveIt fills joints it does not name from the
    scene's robot state); a joint goal is the first of `goal_constraints`. Robot states
    may name joints the URDF lacks (captured on a fuller robot): they are ignored with a
    warning; goal constraints, which are the user's intent, may not.
    """
    base = robot.neutral()
    if scene.joint_names:
        base = robot.configuration_from_names(
            scene.joint_names,
            scene.joint_positions,
            "scene robot_state",
            base=base,
            ignore_unknown=True,
        )
    start = robot.configuration_from_names(
        request.start_names,
        request.start_positions,
        "request start_state",
        base=base,
        ignore_unknown=True,
    )
    if not request.joint_goals:
        goal = pose_goal_from_moveit(robot, request.pose_goals)
    else:
        g = request.joint_goals[0]
        goal = JointGoal(
            robot.configuration_from_names(
                list(g), list(g.values()), "goal joint_constraints", base=start
            )
        )
    constraints = []
    if request.path_constraints:
        constraints = constraints_from_moveit(robot, request.path_constraints)
    return Problem(robot, scene.world, start, goal, name=name, constraints=constraints)


def pose_goal_from_moveit(robot: Robot, pose_goals: list[dict[str, Any]]) -> TaskGoal:
    """A goal from MoveIt `goal_constraints` with position and/or orientation constraints.

    Each `Constraints` entry becomes one alternative: the target position is the centre of
    the constraint region (plus `target_point_offset` in the link frame), the tolerance its
    extent (sphere radius, or half the box's smallest side); the orientation tolerance is
    the largest absolute axis tolerance.
    """
    alts: list[PoseGoal] = []
    for i, c in enumerate(pose_goals):
        where = f"goal_constraints[{i}]"
        pcs, ocs = c.get("position_constraints") or [], c.get("orientation_constraints") or []
        links = {p.get("link_name") for p in pcs} | {o.get("link_name") for o in ocs}
        if len(links) != 1 or None in links:
            raise InvalidValue(
                where, f"position/orientation constraints must name one link, got {links}"
            )
        frame = str(links.pop())
        robot.frame_id(frame)
        T = np.eye(4)
        ptol, otol = np.inf, np.inf
        if pcs:
            pc = pcs[0]
            region = pc.get("constraint_region") or {}
            prims = region.get("primitives") or []
            poses = region.get("primitive_poses") or []
            if not prims or len(prims) != len(poses):
                raise InvalidValue(
                    f"{where}.position_constraints[0]", "needs one region primitive with a pose"
                )
            centre = read_ros_pose(poses[0], f"{where} region pose")
            dims = prims[0].get("dimensions") or []
            kind = {1: "box", 2: "sphere"}.get(prims[0].get("type"), prims[0].get("type"))
            if kind == "sphere" and len(dims) == 1:
                ptol = float(dims[0])
            elif kind == "box" and len(dims) == 3:
                ptol = 0.5 * float(min(dims))
            else:
                raise InvalidValue(
                    f"{where} region", f"unsupported primitive {prims[0]!r} (box or sphere)"
                )
            offset = np.asarray(_offset(pc.get("target_point_offset")), dtype=float)
            T[:3, 3] = centre[:3, 3]
        if ocs:
            oc = ocs[0]
            q = oc.get("orientation") or [0, 0, 0, 1]
            if isinstance(q, Mapping):
                q = [q.get("x", 0), q.get("y", 0), q.get("z", 0), q.get("w", 1)]
            T[:3, :3] = pose_from_xyz_quat([0, 0, 0], q)[:3, :3]
            otol = max(float(oc.get(f"absolute_{a}_axis_tolerance", 0.01)) for a in "xyz")
        if pcs and np.any(offset):
            if not ocs:
                raise InvalidValue(where, "target_point_offset needs an orientation constraint")
            T[:3, 3] -= (
                T[:3, :3] @ offset
            )  # the offset point, not the frame origin, is at the centre
        if np.isinf(ptol):
            raise InvalidValue(where, "a pose goal needs a position constraint")
        alts.append(PoseGoal(frame, T, ptol, otol))
    return alts[0] if len(alts) == 1 else GoalSet(tuple(alts))


def _offset(v: Any) -> list[float]:
    if v is None:
        return [0.0, 0.0, 0.0]
    if isinstance(v, Mapping):
        return [float(v.get("x", 0)), float(v.get("y", 0)), float(v.get("z", 0))]
    return [float(x) for x in v]
