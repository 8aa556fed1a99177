"""The robot: a Pinocchio model reduced to a planning group, its joints, frames and geometry.

Joints outside the group are locked at given values (MoveIt semantics: the request's
start state). The planning vector, its bounds and its checks belong to the robot's
`ConfigurationSpace` (`robot.space`, `planner.model.configuration_space`).
"""

from __future__ import annotations

import copy
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import replace
from functools import cached_property
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from planner.errors import FrameNotFound, InvalidValue, JointNotFound, SceneFileError
from planner.model.configuration_space import ConfigurationSpace, Joint, JointKind
from planner.model.erd import RobotSource, erd_robot, erd_share_dir
from planner.model.urdf import (
    SrdfInfo,
    UrdfInfo,
    UrdfJoint,
    check_meshes,
    group_joint_names,
    read_srdf,
    read_urdf,
)

_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
_CONTINUOUS = (
    "JointModelRUBX",
    "JointModelRUBY",
    "JointModelRUBZ",
    "JointModelRevoluteUnboundedUnaligned",
)
_PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")
_AXES = {
    "X": np.array([1.0, 0.0, 0.0]),
    "Y": np.array([0.0, 1.0, 0.0]),
    "Z": np.array([0.0, 0.0, 1.0]),
}


def joint_axis(joint_model) -> np.ndarray:
    """Unit axis (3,) of a one-DoF Pinocchio joint, in the joint's own frame."""
    short = joint_model.shortname()
    if "Unaligned" in short:
        axis = np.array(joint_model.extract().axis, dtype=float)
        return axis / np.linalg.norm(axis)
    return _AXES[short[-1]]


def _default_package_dirs(urdf: str) -> list[str]:
    here = Path(urdf).resolve().parent
    return [str(here), str(here.parent), erd_share_dir()]


def _locked_configuration(
    full: pin.Model, group_names: Sequence[str], locked: dict[str, float], urdf: UrdfInfo
) -> tuple[dict[str, float], list[int], np.ndarray]:
    """Values of the joints outside the group, their ids, and the full configuration they fix.

    A locked joint takes its given value, else 0 clipped into its limits (MoveIt's start
    state semantics fill the given ones); floating or planar joints stay neutral.
    """
    movable = {full.names[j.id]: j for j in full.joints[1:]}
    for n in locked:
        if n not in movable and n not in urdf.joints:
            raise JointNotFound(n, movable)
    q_ref = pin.neutral(full)
    values: dict[str, float] = {}
    ids = []
    for n, jm in movable.items():
        if n in group_names:
            continue
        value = float(locked.get(n, 0.0))
        if jm.nq == 1:
            lo = full.lowerPositionLimit[jm.idx_q]
            hi = full.upperPositionLimit[jm.idx_q]
            if n not in locked:
                value = float(np.clip(value, lo, hi))
            q_ref[jm.idx_q] = value
        elif jm.shortname() in _CONTINUOUS:
            q_ref[jm.idx_q : jm.idx_q + 2] = (np.cos(value), np.sin(value))
        values[n] = value
        ids.append(jm.id)
    return values, ids, q_ref


class Robot:
    """A robot model reduced to its planning group.

    Owns the Pinocchio model and geometry models, the group's joint table, frames,
    links and collision geometry. Its `space` (a `ConfigurationSpace`) owns the planning
    vector `q`: bounds, wrapping, the map to Pinocchio's configuration, and the checks
    of user configurations.
    """

    def __init__(
        self,
        urdf: str | os.PathLike,
        srdf: str | os.PathLike | None = None,
        *,
        group: str | None = None,
        joints: Sequence[str] | None = None,
        locked: Mapping[str, float] | None = None,
        package_dirs: Sequence[str] = (),
        name: str | None = None,
    ):
        urdf = os.fspath(urdf)
        if not os.path.isfile(urdf):
            raise SceneFileError(urdf, "URDF file not found")
        self.urdf_path = urdf
        self.srdf_path = os.fspath(srdf) if srdf is not None else None
        self.package_dirs = list(package_dirs) + _default_package_dirs(urdf)
        self.urdf: UrdfInfo = read_urdf(urdf, self.package_dirs)
        check_meshes(self.urdf)
        self.srdf: SrdfInfo = read_srdf(self.srdf_path) if self.srdf_path else SrdfInfo()
        self.name = name or self.urdf.name
        try:
            full = pin.buildModelFromUrdf(urdf)
            collision = pin.buildGeomFromUrdf(
                full, urdf, pin.COLLISION, package_dirs=self.package_dirs
            )
        except (RuntimeError, ValueError) as e:
            raise SceneFileError(urdf, f"Pinocchio cannot build the model ({e})") from None
        self.full_model = full
        self.group_name = group
        group_names = self._group_joints(full, group, joints)
        self.locked, lock_ids, q_ref = _locked_configuration(
            full, group_names, dict(locked or {}), self.urdf
        )
        self._reduction = (lock_ids, q_ref)
        if lock_ids:
            self.model, (self.collision_model,) = pin.buildReducedModel(
                full, [collision], lock_ids, q_ref
            )
        else:
            self.model, self.collision_model = full, collision
        self._set_joints(group_names, "planning group")
        self._no_extra_geometry()

    @property
    def visual_model(self) -> pin.GeometryModel:
        """The visual geometry (display meshes), loaded on first use.

        Planning never reads it, and loading it is most of the cost of building a robot
        (the Panda's visual meshes: about 0.9 s of 1 s).
        """
        visual = self.__dict__.get("_visual_model")
        if visual is None:
            visual = self._load_visual_model()
            self.__dict__["_visual_model"] = visual
        return visual

    @visual_model.setter
    def visual_model(self, visual: pin.GeometryModel) -> None:
        self.__dict__["_visual_model"] = visual

    def _load_visual_model(self) -> pin.GeometryModel:
        """The URDF's visual geometry on `self.model` (reduced as the collision geometry is)."""
        urdf = self.urdf_path
        try:
            visual = pin.buildGeomFromUrdf(
                self.full_model, urdf, pin.VISUAL, package_dirs=self.package_dirs
            )
        except (RuntimeError, ValueError) as e:
            raise SceneFileError(urdf, f"Pinocchio cannot build the model ({e})") from None
        lock_ids, q_ref = self._reduction
        if lock_ids:
            _, (visual,) = pin.buildReducedModel(self.full_model, [visual], lock_ids, q_ref)
        return visual

    def _group_joints(
        self, full: pin.Model, group: str | None, joints: Sequence[str] | None
    ) -> list[str]:
        """The movable joints of the planning group, in the model's joint order."""
        movable = {full.names[j.id] for j in full.joints[1:]}
        if joints is not None:
            wanted = list(joints)
        elif group is not None:
            wanted = group_joint_names(self.srdf, self.urdf, group)
        else:
            wanted = list(full.names[1:])
        names: list[str] = []
        for n in wanted:
            if n in movable:
                if n not in names:
                    names.append(n)
            elif n not in self.urdf.joints:  # fixed or floating joints carry no variable
                raise JointNotFound(n, movable)
        if not names:
            raise InvalidValue("planning group", f"'{group or joints}' has no movable joint")
        return sorted(names, key=full.getJointId)

    def _set_joints(self, names: Sequence[str], what: str) -> None:
        """The joint table of `self.model` (kinds, limits) for `names`, and its space."""
        jl: list[Joint] = []
        pin_slices: list[tuple[int, int]] = []
        for i, n in enumerate(names):
            jm = self.model.joints[self.model.getJointId(n)]
            kind = _kind(jm.shortname(), n)
            if kind == "continuous":
                lo, hi = -np.inf, np.inf
            else:
                lo = float(self.model.lowerPositionLimit[jm.idx_q])
                hi = float(self.model.upperPositionLimit[jm.idx_q])
                if not lo < hi:
                    raise InvalidValue(f"joint '{n}'", f"limits [{lo}, {hi}] are empty")
            jl.append(Joint(n, kind, lo, hi, i))
            pin_slices.append((jm.idx_q, jm.nq))
        if not jl or self.model.nv != len(jl):
            raise InvalidValue(what, "needs one-degree-of-freedom joints only")
        self.joints: tuple[Joint, ...] = tuple(jl)
        self.dof = len(jl)
        self.space = ConfigurationSpace(
            self.joints,
            tuple(pin_slices),
            self.model.nq,
            locked=tuple(self.locked),
            other_joints=frozenset(self.locked) | frozenset(self.urdf.joints),
            group_states=_group_states(self.srdf, self.group_name),
        )

    @classmethod
    def from_source(
        cls,
        src: RobotSource,
        *,
        group: str | None = None,
        joints: Sequence[str] | None = None,
        locked: Mapping[str, float] | None = None,
        name: str | None = None,
    ) -> Robot:
        """Build from a `RobotSource`, using its default group when none is given."""
        if group is None and joints is None:
            group = src.default_group
            joints = src.default_joints or None
        return cls(
            src.urdf,
            src.srdf,
            group=group,
            joints=joints,
            locked=locked,
            package_dirs=src.package_dirs,
            name=name,
        )

    @classmethod
    def from_name(cls, name: str, **kwargs) -> Robot:
        """An example-robot-data robot by name, e.g. `Robot.from_name("panda")`."""
        return cls.from_source(erd_robot(name), name=name, **kwargs)

    @classmethod
    def from_models(
        cls,
        model: pin.Model,
        collision_model: pin.GeometryModel,
        visual_model: pin.GeometryModel,
        *,
        name: str,
        srdf: SrdfInfo | None = None,
        group: str | None = None,
    ) -> Robot:
        """A robot from a Pinocchio model built in code (e.g. from a DH table), without a URDF.

        Every joint of `model` is a planning joint (nothing is locked). `srdf` may carry
        groups (a chain's tip becomes `tip_frame`) and disabled collision pairs.
        """
        self = cls.__new__(cls)
        self.urdf_path = None
        self.srdf_path = None
        self.package_dirs = []
        self.urdf = _urdf_info_from_model(model, name)
        self.srdf = srdf if srdf is not None else SrdfInfo()
        self.name = name
        self.full_model = model
        self.group_name = group
        self.locked = {}
        self.model, self.collision_model, self.visual_model = model, collision_model, visual_model
        self._set_joints([model.names[jm.id] for jm in model.joints[1:]], f"robot '{name}'")
        self._no_extra_geometry()
        return self

    def _no_extra_geometry(self) -> None:
        """No attached bodies, no padding: the URDF's collision geometry as it is."""
        self.attached: tuple[Any, ...] = ()  # what the attached geometry stands for
        self.attached_geometry: frozenset[int] = frozenset()  # their collision geometry indices
        self.padding: Any = None  # the padding asked for (planner.world.CollisionPadding)
        self.geometry_margins = np.zeros(self.collision_model.ngeoms)  # [m] per geometry

    # -- derived robots (attached bodies, padding) ------------------------------------

    def _derived(self, model: pin.Model, collision_model: pin.GeometryModel) -> Robot:
        """A shallow copy on new models, with every cached property dropped."""
        robot = copy.copy(self)
        for name in _CACHED:
            robot.__dict__.pop(name, None)
        robot.model, robot.collision_model = model, collision_model
        return robot

    def with_collision_geometry(
        self,
        objects: Sequence[pin.GeometryObject],
        disabled_pairs: Iterable[frozenset[str]] = (),
        attached: Sequence[Any] = (),
    ) -> Robot:
        """A copy of this robot that carries `objects` as collision geometry of their own.

        Each object becomes a BODY frame named after it, a child of its `parentFrame` (a
        link) at its placement, so `geometry_link` names it ("glass <-> shelf") and it can
        be a task frame. The kinematic chain is shared (the copy of the model only adds
        frames). `disabled_pairs` (pairs of body names) join the SRDF's disabled pairs;
        every other pair of an object with robot geometry is checked, whatever joint
        carries it (`planner.collision.body_pairs`). `attached` records what the objects
        stand for (viewers draw them from it).
        """
        model = pin.Model(self.model)
        gm = self.collision_model.copy()
        taken = set(self.frame_names)
        added = []
        for obj in objects:
            if obj.name in taken:
                raise InvalidValue(
                    f"attached body '{obj.name}'", "its name is taken by a robot frame: rename it"
                )
            taken.add(obj.name)
            frame = pin.Frame(
                obj.name, obj.parentJoint, obj.parentFrame, obj.placement, pin.FrameType.BODY
            )
            g = obj.copy()
            g.parentFrame = model.addFrame(frame, False)
            added.append(gm.addGeometryObject(g))
        robot = self._derived(model, gm)
        robot.srdf = replace(
            self.srdf,
            disabled_collisions=self.srdf.disabled_collisions | frozenset(disabled_pairs),
        )
        robot.attached = self.attached + tuple(attached)
        robot.attached_geometry = self.attached_geometry | frozenset(added)
        robot.geometry_margins = np.concatenate([self.geometry_margins, np.zeros(len(added))])
        return robot

    def with_padding(
        self,
        geometries: Mapping[int, pin.GeometryObject],
        margins: np.ndarray,
        padding: Any,
    ) -> Robot:
        """A copy of this robot whose collision geometry object i is `geometries[i]` where given.

        `margins` (ngeoms,) [m] is padding the geometry itself does not hold (meshes):
        every checker keeps geometry i at least `margins[i]` farther from everything it
        is checked against. `padding` records what was asked for (reports).
        """
        margins = np.asarray(margins, dtype=float).reshape(-1)
        if margins.shape != (self.collision_model.ngeoms,):
            raise InvalidValue("padding", f"expected {self.collision_model.ngeoms} margins")
        gm = self.collision_model.copy()
        for i, g in geometries.items():
            gm.geometryObjects[i] = g
        robot = self._derived(self.model, gm)
        robot.geometry_margins = margins.copy()
        robot.padding = padding
        return robot

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, group={self.group_name!r}, dof={self.dof})"

    @property
    def joint_names(self) -> list[str]:
        """Names of the planning group's joints, in planning-vector order."""
        return [j.name for j in self.joints]

    # -- kinematics -------------------------------------------------------------------

    @cached_property
    def frame_names(self) -> list[str]:
        """Every frame of the reduced model (links, joints, fixed frames)."""
        return [f.name for f in self.model.frames]

    @cached_property
    def link_names(self) -> list[str]:
        """Every link (body frame) of the reduced model."""
        return [f.name for f in self.model.frames if f.type == pin.FrameType.BODY]

    def frame_id(self, name: str) -> int:
        """Pinocchio frame index of a frame name; raise `FrameNotFound` listing the links."""
        if not self.model.existFrame(name):
            raise FrameNotFound(name, self.link_names)
        return self.model.getFrameId(name)

    @cached_property
    def tip_frame(self) -> str:
        """The default end-effector frame: the SRDF chain's tip, else the last joint's child."""
        if self.group_name and self.group_name in self.srdf.groups:
            chains = self.srdf.groups[self.group_name].chains
            if chains and self.model.existFrame(chains[-1][1]):
                return chains[-1][1]
        child = self.urdf.joints[self.joints[-1].name].child
        return child if self.model.existFrame(child) else self.model.frames[-1].name

    @cached_property
    def thinnest_link(self) -> float:
        """The smallest side [m] of the links' bounding boxes (each link's shapes together).

        Used with the thinnest obstacle to choose how far robot points may move between two
        checked states while planning.
        """
        corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
        boxes: dict[str, list[np.ndarray]] = {}
        for i, g in enumerate(self.collision_model.geometryObjects):
            geo = g.geometry.clone()  # never touch shared geometry: live broad phases cache it
            geo.computeLocalAABB()
            lo, hi = np.asarray(geo.aabb_local.min_), np.asarray(geo.aabb_local.max_)
            pts = lo + corners * (hi - lo)
            M = self.model.frames[g.parentFrame].placement.inverse() * g.placement  # link frame
            pts = pts @ M.rotation.T + M.translation
            boxes.setdefault(self.geometry_link(i), []).append(pts)
        sides = [np.ptp(np.vstack(b), axis=0).min() for b in boxes.values()]
        return float(min(sides)) if sides else 0.0

    @cached_property
    def collision_hulls(self) -> list:
        """Convex hulls of the collision meshes (other shapes copied), in geometry order.

        Built once per robot (about 15 ms for the Panda); callers clone before use.
        """
        hulls = []
        for g in self.collision_model.geometryObjects:
            geo = g.geometry.clone()
            if isinstance(geo, coal.BVHModelBase) and geo.num_vertices >= 4:
                geo.buildConvexHull(True, "Qt")
                geo = geo.convex
            hulls.append(geo)
        return hulls

    def geometry_link(self, geometry_index: int) -> str:
        """The link (body frame name) that carries a collision geometry."""
        g = self.collision_model.geometryObjects[geometry_index]
        return self.model.frames[g.parentFrame].name


_CACHED = tuple(k for k, v in vars(Robot).items() if isinstance(v, cached_property))


def _group_states(srdf: SrdfInfo, group: str | None) -> dict[str, dict[str, float]]:
    """The SRDF's group states by name: the group's own (or a group-less one) first, else any."""
    own: dict[str, dict[str, float]] = {}
    any_group: dict[str, dict[str, float]] = {}
    for (g, name), values in srdf.group_states.items():
        any_group.setdefault(name, values)
        if group is None or g in (group, ""):
            own.setdefault(name, values)
    return any_group | own


def _urdf_info_from_model(model: pin.Model, name: str) -> UrdfInfo:
    """The URDF view (links, movable joints) of a model built in code; it has no meshes."""
    bodies = [f for f in model.frames if f.type == pin.FrameType.BODY]
    link_of: dict[int, str] = {}
    for f in bodies:
        link_of.setdefault(f.parentJoint, f.name)
    joints = {}
    for jm in model.joints[1:]:
        jname = model.names[jm.id]
        parent = link_of.get(model.parents[jm.id], model.frames[0].name)
        kind = _kind(jm.shortname(), jname)  # the URDF type names: revolute, continuous, prismatic
        joints[jname] = UrdfJoint(jname, kind, parent, link_of.get(jm.id, jname))
    return UrdfInfo(name, tuple(f.name for f in bodies), joints, ())


def _kind(shortname: str, name: str) -> JointKind:
    if shortname in _REVOLUTE:
        return "revolute"
    if shortname in _CONTINUOUS:
        return "continuous"
    if shortname in _PRISMATIC:
        return "prismatic"
    raise InvalidValue(f"joint '{name}'", f"type {shortname} cannot be planned for (lock it)")
