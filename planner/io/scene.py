"""The native scene format: one YAML file with robot, obstacles, start, goal and planner settings.

See `docs/scene-format.md`. Every mapping is checked against its known keys, so a
typo is an error that lists the keys this library knows.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from planner.collision.attached import attach
from planner.collision.padding import pad
from planner.constraints.base import Constraint
from planner.errors import InvalidValue, MissingKey, UnknownName, quote
from planner.io.constraint_spec import constraints_from_spec
from planner.io.dh_spec import robot_from_dh_spec
from planner.io.goal_spec import pose_goal_from_spec
from planner.io.joint_limits import scene_limits
from planner.io.moveit.messages import MAX_OBSTACLES, MoveItScene, read_planning_scene
from planner.io.moveit.problem import attached_bodies
from planner.io.world_spec import (
    PADDING_KEYS,
    read_attached,
    read_obstacle,
    read_padding,
    read_path,
    resolve,
)
from planner.io.yamlio import (
    check_keys,
    load_document,
    mapping,
    number,
    numbers,
    sequence,
    text,
)
from planner.io.yamlio import name as read_name
from planner.model.erd import erd_robot
from planner.model.robot import Robot
from planner.planning.planners import settings_from_mapping
from planner.planning.problem import JointGoal, Problem
from planner.planning.settings import ConstrainedSettings, MotionCheckSettings, PlanSettings
from planner.trajectory.limits import JointLimitsSpec, robot_limits
from planner.world.attached import AttachedBody
from planner.world.world import Obstacle, World

SCENE_KEYS = {
    "name",
    "description",
    "robot",
    "obstacles",
    "attached",
    "allowed_collisions",
    "start",
    "goal",
    "planner",
    "collision",
    "constraints",
    "moveit_scene",
    "view",
    "limits",
}
ROBOT_KEYS = {"name", "urdf", "srdf", "package_dirs", "group", "joints", "locked", "dh"}
PLANNER_KEYS = {
    "name",
    "time_limit",
    "seed",
    "simplify",
    "simplify_time",
    "check_budget",
    "settings",
    "planning_step",
    "verify_step",
}
COLLISION_KEYS = {"backend", "convex_hulls", *PADDING_KEYS}


@dataclass
class SceneSpec:
    """A scene file, read: the problem plus the planner settings the file asks for."""

    path: str
    name: str
    problem: Problem
    planner: dict[str, Any] = field(default_factory=dict)  # the `planner:` mapping, checked
    collision: dict[str, Any] = field(default_factory=dict)  # the `collision:` mapping, checked
    constrained: ConstrainedSettings | None = None  # from a `constraints:` mapping
    limits: JointLimitsSpec | None = None  # from a `limits:` mapping (time parameterisation)

    @property
    def robot(self) -> Robot:
        """The scene's robot."""
        return self.problem.robot

    @property
    def world(self) -> World:
        """The scene's obstacles and allowed collisions."""
        return self.problem.world


def _locked(d: Mapping[str, Any]) -> dict[str, float]:
    """`robot.locked`: joint name -> finite value."""
    out: dict[str, float] = {}
    for k, v in mapping(d.get("locked") or {}, "robot.locked").items():
        joint = read_name(k, "robot.locked")
        out[joint] = number(v, f"robot.locked.{joint}")
    return out


def read_robot(d: Any, base: str, *, locked_extra: Mapping[str, float] | None = None) -> Robot:
    """The `robot:` mapping: an example-robot-data name, or a URDF (+SRDF), or a DH table."""
    check_keys(d, ROBOT_KEYS, "robot")
    sources = [k for k in ("urdf", "dh") if k in d]
    if len(sources) > 1:
        raise InvalidValue("robot", "give one of `name`, `urdf` or `dh`, not both `urdf` and `dh`")
    if "urdf" in d and "name" in d:
        raise InvalidValue(
            "robot",
            "`name` picks an example-robot-data robot and `urdf` your own: give one "
            "(a URDF robot is named by its URDF)",
        )
    locked = _locked(d)
    locked.update(locked_extra or {})
    group = read_name(d["group"], "robot.group") if d.get("group") is not None else None
    joints = d.get("joints")
    if joints is not None and (
        not isinstance(joints, list) or not all(isinstance(j, str) for j in joints)
    ):
        raise InvalidValue("robot.joints", "expected a list of joint names")
    if "dh" in d:
        name = read_name(d["name"], "robot.name") if "name" in d else None
        return robot_from_dh_spec(d["dh"], name=name)
    if "urdf" in d:
        pkgs = d.get("package_dirs") or []
        if not isinstance(pkgs, list):
            raise InvalidValue(
                "robot.package_dirs", f"expected a list of folders, got {quote(pkgs)}"
            )
        srdf = d.get("srdf")
        return Robot(
            resolve(read_path(d["urdf"], "robot.urdf"), base),
            resolve(read_path(srdf, "robot.srdf"), base) if srdf is not None else None,
            group=group,
            joints=joints,
            locked=locked,
            package_dirs=[resolve(read_path(p, "robot.package_dirs"), base) for p in pkgs],
        )
    if "name" in d:
        name = read_name(d["name"], "robot.name")
        return Robot.from_source(
            erd_robot(name), group=group, joints=joints, locked=locked, name=name
        )
    raise InvalidValue("robot", "needs `name` (example-robot-data robot), `urdf` or `dh`")


def read_configuration(robot: Robot, v: Any, what: str) -> np.ndarray:
    """A configuration: a list in group order, a {joint: value} mapping, or an SRDF state name."""
    if isinstance(v, str):
        return robot.space.named_state(v)
    if isinstance(v, Mapping):
        names = [read_name(k, what) for k in v]
        values = [number(x, f"{what}.{n}") for n, x in zip(names, v.values(), strict=True)]
        return robot.space.configuration_from_names(names, values, what)
    if isinstance(v, list):
        return robot.space.as_configuration(numbers(v, None, what), what)
    raise InvalidValue(
        what, f"expected a list, a mapping of joint values or a state name, got {quote(v)}"
    )


def read_goal(robot: Robot, v: Any, what: str = "goal"):
    """A goal: a configuration (as `read_configuration`), or a pose goal mapping (`frame:` ...)."""
    if isinstance(v, Mapping) and ("frame" in v or "alternatives" in v or "tsr" in v):
        return pose_goal_from_spec(robot, v)
    return JointGoal(read_configuration(robot, v, what))


def load_scene(path: str | os.PathLike) -> SceneSpec:
    """Read a native scene file (see `docs/scene-format.md`)."""
    return load_document(path, _scene)


def _moveit_scene(d: Mapping[str, Any], base: str) -> MoveItScene | None:
    """The scene's `moveit_scene`, read (None when it has none)."""
    if d.get("moveit_scene") is None:
        return None
    return read_planning_scene(resolve(read_path(d["moveit_scene"], "moveit_scene"), base))


def _robot_in_world(
    d: Mapping[str, Any], base: str, robot: Robot, moveit: MoveItScene | None, start: np.ndarray
) -> Robot:
    """The robot carrying the scene's `attached` bodies (its MoveIt scene's first), padded.

    Padding comes from `collision:` (`padding`, `link_padding`, `link_scale`) on top of the
    MoveIt scene's `link_padding` and `link_scale`.
    """
    entries = sequence(d.get("attached"), "attached")
    bodies: list[AttachedBody] = [read_attached(a, i, base) for i, a in enumerate(entries)]
    padding = read_padding(mapping(d.get("collision") or {}, "collision"))
    if moveit is not None:
        carried = [b for a in moveit.attached for b in attached_bodies(robot, a, start)]
        bodies = carried + bodies
        padding = moveit.padding.merged(padding)
    return pad(attach(robot, bodies), padding)


def _obstacles(
    d: Mapping[str, Any], base: str, robot: Robot, start: np.ndarray, moveit: MoveItScene | None
) -> tuple[list[Obstacle], set[frozenset[str]]]:
    """The scene's obstacles (its MoveIt scene's first) and the ACM pairs they bring.

    Point clouds are self-filtered for `robot` (attached bodies included) at `start`.
    """
    entries = sequence(d.get("obstacles"), "obstacles")
    if len(entries) > MAX_OBSTACLES:
        raise InvalidValue("obstacles", f"{len(entries)} obstacles, more than {MAX_OBSTACLES}")
    obstacles = [read_obstacle(o, i, base, robot, start) for i, o in enumerate(entries)]
    allowed: set[frozenset[str]] = set()
    if moveit is not None:
        obstacles = list(moveit.world.obstacles) + obstacles
        allowed |= set(moveit.world.allowed)
        if len(obstacles) > MAX_OBSTACLES:
            raise InvalidValue(
                "obstacles", f"{len(obstacles)} with the MoveIt scene's, more than {MAX_OBSTACLES}"
            )
    taken = set(robot.link_names) & {o.name for o in obstacles}
    if taken:
        raise InvalidValue(
            "obstacles",
            f"names shared with robot links or attached bodies: {', '.join(sorted(taken))}",
        )
    return obstacles, allowed


def _allowed(v: Any, robot: Robot, obstacles: list[Obstacle]) -> set[frozenset[str]]:
    """`allowed_collisions`: pairs of link or obstacle names."""
    known = set(robot.link_names) | {o.name for o in obstacles}
    allowed: set[frozenset[str]] = set()
    for i, pair in enumerate(sequence(v, "allowed_collisions")):
        if not (
            isinstance(pair, list) and len(pair) == 2 and all(isinstance(x, str) for x in pair)
        ):
            raise InvalidValue(
                f"allowed_collisions[{i}]", f"expected [name, name], got {quote(pair)}"
            )
        for n in pair:
            if n not in known:
                raise UnknownName(n, known)
        allowed.add(frozenset(pair))
    return allowed


def _scene(d: Mapping[str, Any], path: str) -> SceneSpec:
    check_keys(d, SCENE_KEYS, "scene")
    base = os.path.dirname(os.path.abspath(path))
    for k in ("robot", "start", "goal"):
        if k not in d:
            raise MissingKey(k, "scene")
    if d.get("description") is not None:
        text(d["description"], "description")
    robot = read_robot(d["robot"], base)
    start = read_configuration(robot, d["start"], "start")
    moveit = _moveit_scene(d, base)
    robot = _robot_in_world(d, base, robot, moveit, start)
    obstacles, allowed = _obstacles(d, base, robot, start, moveit)
    allowed |= _allowed(d.get("allowed_collisions"), robot, obstacles)
    world = World(tuple(obstacles), frozenset(allowed))
    goal = read_goal(robot, d["goal"])
    planner = dict(mapping(d.get("planner") or {}, "planner"))
    check_keys(planner, PLANNER_KEYS, "planner")
    collision = dict(mapping(d.get("collision") or {}, "collision"))
    check_keys(collision, COLLISION_KEYS, "collision")
    constraints: tuple[Constraint, ...] = ()
    constrained = None
    if d.get("constraints"):
        cs = constraints_from_spec(robot, d["constraints"])
        constraints, constrained = cs.constraints, cs.settings
    limits = scene_limits(d["limits"], base) if d.get("limits") else None
    if limits is not None:
        robot_limits(robot, limits)  # joint names and values checked now, naming the file
    name = os.path.splitext(os.path.basename(path))[0]
    if d.get("name") is not None:
        name = read_name(d["name"], "name")
    problem = Problem(robot, world, start, goal, name=name, constraints=constraints)
    spec = SceneSpec(path, name, problem, planner, collision, constrained, limits)
    plan_settings(spec)  # the planner: and collision: values checked now, naming the file
    return spec


def plan_settings(spec: SceneSpec, **overrides: Any) -> PlanSettings:
    """`PlanSettings` from the scene's `planner:`, `collision:` and `constraints:` entries.

    Keys the scene does not give keep `PlanSettings`' defaults; `overrides` that are not
    None win (`planner`, `time_limit`, `seed`, `simplify`, `check_budget`, `backend`).
    """
    p, c = spec.planner, spec.collision
    motion: dict[str, Any] = {k: p[k] for k in ("planning_step", "verify_step") if k in p}
    motion.update({k: c[k] for k in ("backend", "convex_hulls") if k in c})
    if overrides.get("backend") is not None:
        motion["backend"] = overrides["backend"]
    kwargs: dict[str, Any] = {
        k: p[k]
        for k in ("time_limit", "seed", "simplify", "simplify_time", "check_budget")
        if k in p
    }
    if "name" in p:
        kwargs["planner"] = p["name"]
    for k in ("planner", "time_limit", "seed", "simplify", "check_budget"):
        if overrides.get(k) is not None:
            kwargs[k] = overrides[k]
    kwargs["motion"] = MotionCheckSettings(**motion)
    if spec.constrained is not None:
        kwargs["constrained"] = spec.constrained
    settings = PlanSettings(**kwargs)
    if p.get("settings") and settings.planner == p.get("name", settings.planner):
        settings = replace(
            settings, planner_settings=settings_from_mapping(settings.planner, p["settings"])
        )
    return settings
