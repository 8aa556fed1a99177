"""A planning problem from MoveIt messages, and the planner settings a request asks for.

The problem: robot, start state, joint or pose goal, path constraints. What a
`MotionPlanRequest` says beyond the problem is honoured where this library can:
`allowed_planning_time` is the time limit, `planner_id` picks a planner it knows
(`RRTConnectkConfigDefault` or MotionBenchMaker's `BKPIECEGood` name the planner they
are configured from: RRTConnect, BKPIECE1). Fields it cannot honour
(`num_planning_attempts` above 1, velocity and acceleration scaling when no trajectory
is made, trajectory constraints) are named in one warning.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from planner.collision import backend as backend_named
from planner.collision.attached import attach
from planner.collision.padding import pad
from planner.constraints.base import Constraint
from planner.errors import GroupNotFound, InvalidValue, SceneFileError, warn
from planner.io.moveit.constraints import constraints_from_moveit, fixed_frame_pose, vector3
from planner.io.moveit.messages import MoveItAttached, MoveItRequest, MoveItScene, read_primitive
from planner.io.poses import read_ros_pose
from planner.io.yamlio import mapping, name, number, sequence
from planner.kinematics.kinematics import Kinematics
from planner.model.robot import Robot
from planner.model.urdf import read_urdf
from planner.planning.goals import GoalSet, PoseGoal, TaskGoal
from planner.planning.planners import PLANNERS
from planner.planning.problem import Goal, JointGoal, Problem
from planner.planning.settings import MotionCheckSettings, PlanSettings
from planner.world.attached import AttachedBody
from planner.world.shapes import Box, Sphere

_MOVABLE = ("revolute", "continuous", "prismatic")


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
    base = robot.space.neutral()
    if scene.joint_names:
        base = robot.space.configuration_from_names(
            scene.joint_names,
            scene.joint_positions,
            "scene robot_state",
            base=base,
            ignore_unknown=True,
        )
    start = robot.space.configuration_from_names(
        request.start_names,
        request.start_positions,
        "request start_state",
        base=base,
        ignore_unknown=True,
    )
    goal: Goal
    if not request.joint_goals:
        goal = pose_goal_from_moveit(robot, request.pose_goals)
    else:
        g = request.joint_goals[0]
        goal = JointGoal(
            robot.space.configuration_from_names(
                list(g), list(g.values()), "goal joint_constraints", base=start
            )
        )
    robot = robot_in_scene(robot, scene, request, start)
    constraints: tuple[Constraint, ...] = ()
    if request.path_constraints:
        constraints = tuple(constraints_from_moveit(robot, request.path_constraints))
    return Problem(robot, scene.world, start, goal, name=name, constraints=constraints)


def robot_in_scene(
    robot: Robot, scene: MoveItScene, request: MoveItRequest | None, q: np.ndarray
) -> Robot:
    """The robot carrying the scene's and the request's attached objects, padded as the scene says.

    The request's start state wins over the scene's robot state for an object of one id.
    Object poses given in another frame than the link are fixed to the link at `q`.
    """
    given = list(scene.attached) + list(request.attached if request is not None else ())
    bodies: dict[str, AttachedBody] = {}
    for a in given:
        for b in attached_bodies(robot, a, q):
            bodies[b.name] = b
    return pad(attach(robot, list(bodies.values())), scene.padding)


def attached_bodies(robot: Robot, a: MoveItAttached, q: np.ndarray) -> list[AttachedBody]:
    """The bodies of an attached collision object with poses T_link_body (frames resolved at q)."""
    frame = a.frame.lstrip("/")
    if frame in ("", a.link):
        return list(a.bodies)
    if a.link not in robot.link_names:
        return list(a.bodies)  # `attach` names the unknown link
    kin = Kinematics(robot)
    T_world_link = kin.frame_pose(q, a.link)
    world = ("world", robot.model.frames[0].name)
    T_world_frame = np.eye(4) if frame in world else kin.frame_pose(q, robot.frame_id(frame))
    T_link_frame = np.linalg.inv(T_world_link) @ T_world_frame
    return [replace(b, pose=T_link_frame @ b.pose) for b in a.bodies]


def pose_goal_from_moveit(robot: Robot, pose_goals: list[dict[str, Any]]) -> TaskGoal:
    """A goal from MoveIt `goal_constraints` with position and/or orientation constraints.

    Each `Constraints` entry becomes one alternative: the target position is the centre of
    the constraint region (plus `target_point_offset` in the link frame), the tolerance its
    extent (sphere radius, or half the box's smallest side); the orientation tolerance is
    the largest absolute axis tolerance.
    """
    alts = [_pose_goal(robot, c, f"goal_constraints[{i}]") for i, c in enumerate(pose_goals)]
    return alts[0] if len(alts) == 1 else GoalSet(tuple(alts))


def _pose_goal(robot: Robot, c: Mapping[str, Any], where: str) -> PoseGoal:
    """One alternative of a pose goal (see `pose_goal_from_moveit`)."""
    pcs = [
        mapping(p, f"{where}.position_constraints[{k}]")
        for k, p in enumerate(c["position_constraints"])
    ]
    ocs = [
        mapping(o, f"{where}.orientation_constraints[{k}]")
        for k, o in enumerate(c["orientation_constraints"])
    ]
    links = {name(x.get("link_name"), f"{where} link_name") for x in pcs + ocs}
    if len(links) != 1:
        raise InvalidValue(
            where, f"position/orientation constraints must name one link, got {sorted(links)}"
        )
    frame = links.pop()
    robot.frame_id(frame)
    if not pcs:
        raise InvalidValue(where, "a pose goal needs a position constraint")
    pw = f"{where}.position_constraints[0]"
    T = np.eye(4)
    T[:3, 3], ptol = _goal_region(robot, pcs[0], pw)
    offset = vector3(pcs[0].get("target_point_offset"), f"{pw}.target_point_offset")
    otol = np.inf
    if ocs:
        ow = f"{where}.orientation_constraints[0]"
        oc = ocs[0]
        R = read_ros_pose({"orientation": oc.get("orientation", [0, 0, 0, 1])}, f"{ow}.orientation")
        T[:3, :3] = fixed_frame_pose(robot, oc.get("header"), ow)[:3, :3] @ R[:3, :3]
        otol = max(
            number(oc.get(f"absolute_{a}_axis_tolerance", 0.01), f"{ow} tolerance") for a in "xyz"
        )
    if np.any(offset):
        if not ocs:
            raise InvalidValue(where, "target_point_offset needs an orientation constraint")
        T[:3, 3] -= T[:3, :3] @ offset  # the offset point, not the frame origin, is at the centre
    return PoseGoal(frame, T, ptol, otol)


def _goal_region(robot: Robot, pc: Mapping[str, Any], where: str) -> tuple[np.ndarray, float]:
    """(centre (3,) in the world, tolerance [m]) of a position constraint's region."""
    rw = f"{where}.constraint_region"
    region = mapping(pc.get("constraint_region") or {}, rw)
    prims = sequence(region.get("primitives"), f"{rw}.primitives")
    poses = sequence(region.get("primitive_poses"), f"{rw}.primitive_poses")
    if not prims or len(prims) != len(poses):
        raise InvalidValue(where, "needs one region primitive with a pose")
    shape = read_primitive(prims[0], f"{rw}.primitives[0]")
    T = fixed_frame_pose(robot, pc.get("header"), where) @ read_ros_pose(
        poses[0], f"{rw}.primitive_poses[0]"
    )
    if isinstance(shape, Sphere):
        return T[:3, 3], shape.radius
    if isinstance(shape, Box):
        return T[:3, 3], 0.5 * min(shape.size)
    raise InvalidValue(rw, f"unsupported primitive {type(shape).__name__} (box or sphere)")


def robot_for_request(
    request: MoveItRequest,
    urdf: str,
    srdf: str | None = None,
    *,
    group: str | None = None,
    package_dirs: Sequence[str] = (),
) -> Robot:
    """The robot for a request: its group (or `group`), joints outside it locked at the start.

    A group comes from an SRDF: without one, or with a file that defines no group (a URDF
    given as the SRDF), the error says so instead of listing no groups.
    """
    group = group or request.group
    if group is not None and srdf is None:
        raise InvalidValue(
            "planning group", f"'{group}' needs an SRDF (groups come from one): give --srdf"
        )
    info = read_urdf(urdf, list(package_dirs))
    movable = {n for n, j in info.joints.items() if j.type in _MOVABLE}
    locked = {n: v for n, v in locked_from_request(request).items() if n in movable}
    try:
        return Robot(urdf, srdf, group=group, locked=locked, package_dirs=package_dirs)
    except GroupNotFound as e:
        if e.known or srdf is None:
            raise
        raise SceneFileError(
            os.fspath(srdf),
            f"defines no planning group (is it an SRDF?); group '{group}' was asked for",
        ) from None


def planner_from_id(planner_id: str) -> str | None:
    """The planner a MoveIt `planner_id` names, or None if it names none this library has.

    Accepts a planner's name (`RRTConnect`), MoveIt's forms (`geometric::RRTConnect`,
    `panda_arm[RRTConnectkConfigDefault]`), and configuration names that start with a
    planner's name (`BKPIECEGood`: BKPIECE1); a name that is not exact gives a warning.
    """
    text = planner_id.strip()
    if "[" in text and text.endswith("]"):
        text = text[text.index("[") + 1 : -1]
    text = text.removeprefix("geometric::")
    if text in PLANNERS:
        return text
    best: tuple[str, str] | None = None  # (planner, the prefix it matched)
    for known in PLANNERS:
        for base in (known, known.removesuffix("1")):
            if not text.startswith(base):
                continue
            rest = text[len(base) :]
            if rest[:1].islower() and not rest.startswith("kConfig"):
                continue  # RRTsharp is not RRT
            if best is None or len(base) > len(best[1]):
                best = (known, base)
    if best is None:
        return None
    warn(f"planner_id '{planner_id}': planning with {best[0]}, the planner it is configured from")
    return best[0]


def request_settings(
    request: MoveItRequest,
    *,
    planner: str | None = None,
    time_limit: float | None = None,
    seed: int | None = None,
    simplify: bool = True,
    check_budget: int | None = None,
    backend: str | None = None,
    timed: bool = False,
) -> PlanSettings:
    """`PlanSettings` for a request; arguments that are not None win over the request.

    The time limit is `allowed_planning_time` when `time_limit` is None (PlanSettings'
    default when the request gives none); the planner is the one `planner_id` names
    (see `planner_from_id`), else RRTConnect. `timed`: a trajectory will be made, so the
    velocity and acceleration scaling factors are used.
    """
    if planner is None and request.planner_id:
        planner = planner_from_id(request.planner_id)
        if planner is None:
            warn(f"planner_id '{request.planner_id}' is not a planner here: using RRTConnect")
    if time_limit is None:
        time_limit = request.allowed_planning_time
    ignored = [f for f in request.unsupported]
    if request.num_planning_attempts > 1:
        ignored.append(
            f"num_planning_attempts {request.num_planning_attempts} (one attempt is made)"
        )
    for field in ("max_velocity_scaling_factor", "max_acceleration_scaling_factor"):
        value = getattr(request, field)
        if not timed and value not in (None, 0, 1):
            ignored.append(f"{field} {value:g} (no trajectory is made)")
    if ignored:
        warn(f"motion plan request: ignoring {'; '.join(ignored)}")
    kwargs: dict[str, Any] = {
        "simplify": simplify,
        "motion": MotionCheckSettings(backend=backend_named(backend or "coal")),
    }
    given = (
        ("planner", planner),
        ("time_limit", time_limit),
        ("seed", seed),
        ("check_budget", check_budget),
    )
    for key, value in given:
        if value is not None:
            kwargs[key] = value
    return PlanSettings(**kwargs)
