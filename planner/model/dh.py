"""Denavit-Hartenberg tables (standard and Craig's modified convention) to Pinocchio robots.

A row holds `a`, `alpha`, `d`, `theta` and the joint type. Revolute joints add the
joint variable to `theta` (which is then the zero offset), prismatic ones add it to `d`;
`fixed` rows (a flange, a tool) add nothing. The link transforms (Denavit and Hartenberg
1955; Craig, "Introduction to Robotics", 2005, eq. 3.6):

    modified (Craig):  T_{i-1,i} = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)
    standard:          T_{i-1,i} = RotZ(theta_i) TransZ(d_i) TransX(a_i) RotX(alpha_i)

In a modified row, `a` and `alpha` are those of the previous link (`a_{i-1}`,
`alpha_{i-1}`), as in Craig's tables. Forward kinematics is the product
`T_0N = T_01 T_12 ... T_(N-1)N` (`dh_forward_kinematics`, plain numpy); `model_from_dh`
builds the same chain as a Pinocchio model, with one `link<i>` frame per DH frame and
a `tool` frame at the end of the table.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import coal
import numpy as np
import pinocchio as pin

from planner.errors import InvalidValue
from planner.model.robot import Robot
from planner.model.spatial import se3
from planner.model.urdf import GroupSpec, SrdfInfo

Convention = Literal["standard", "modified"]
RowKind = Literal["revolute", "prismatic", "fixed"]
CONVENTIONS = ("standard", "modified")
ROW_KINDS = ("revolute", "prismatic", "fixed")


@dataclass(frozen=True)
class DhRow:
    """One row of a DH table: link length and twist, offset and angle, joint type, limits."""

    a: float = 0.0  # [m] (modified: a_{i-1})
    alpha: float = 0.0  # [rad] (modified: alpha_{i-1})
    d: float = 0.0  # [m]; the zero offset of a prismatic joint
    theta: float = 0.0  # [rad]; the zero offset of a revolute joint
    kind: RowKind = "revolute"
    lower: float = -np.pi  # [rad] or [m]
    upper: float = np.pi  # [rad] or [m]
    name: str | None = None  # joint name; default joint<i>, counting movable rows from 1


@dataclass(frozen=True)
class DhTable:
    """A DH table with its convention, base placement and tool transform."""

    rows: tuple[DhRow, ...]
    convention: Convention = "modified"
    base: np.ndarray = field(default_factory=lambda: np.eye(4))  # T_world_base (4, 4)
    tool: np.ndarray = field(default_factory=lambda: np.eye(4))  # T_last_tool (4, 4)

    def __post_init__(self):
        if self.convention not in CONVENTIONS:
            raise InvalidValue("DH convention", f"'{self.convention}' is not one of {CONVENTIONS}")
        rows = tuple(self.rows)
        if not any(r.kind != "fixed" for r in rows):
            raise InvalidValue("DH table", "needs at least one revolute or prismatic row")
        for i, r in enumerate(rows):
            if r.kind not in ROW_KINDS:
                raise InvalidValue(f"DH row {i}", f"type '{r.kind}' is not one of {ROW_KINDS}")
            if r.kind != "fixed" and not r.lower < r.upper:
                raise InvalidValue(f"DH row {i}", f"limits [{r.lower}, {r.upper}] are empty")
        for k in ("base", "tool"):
            T = np.asarray(getattr(self, k), dtype=float)
            if T.shape != (4, 4) or not np.all(np.isfinite(T)):
                raise InvalidValue(
                    f"DH {k}", f"expected a finite 4x4 transform, got shape {T.shape}"
                )
            object.__setattr__(self, k, T)
        object.__setattr__(self, "rows", rows)

    @property
    def dof(self) -> int:
        """Number of movable rows."""
        return sum(r.kind != "fixed" for r in self.rows)

    def joint_names(self) -> list[str]:
        """Names of the movable rows, in order."""
        names, k = [], 0
        for r in self.rows:
            if r.kind != "fixed":
                k += 1
                names.append(r.name or f"joint{k}")
        return names


def rot_x(angle: float) -> np.ndarray:
    """Homogeneous rotation about x (4, 4)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rot_z(angle: float) -> np.ndarray:
    """Homogeneous rotation about z (4, 4)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def trans_x(dist: float) -> np.ndarray:
    """Homogeneous translation along x (4, 4)."""
    T = np.eye(4)
    T[0, 3] = dist
    return T


def trans_z(dist: float) -> np.ndarray:
    """Homogeneous translation along z (4, 4)."""
    T = np.eye(4)
    T[2, 3] = dist
    return T


def dh_transform(
    a: float, alpha: float, d: float, theta: float, convention: Convention
) -> np.ndarray:
    """The link transform T_{i-1,i} (4, 4) of one row, in the given convention."""
    if convention == "modified":
        return rot_x(alpha) @ trans_x(a) @ rot_z(theta) @ trans_z(d)
    if convention == "standard":
        return rot_z(theta) @ trans_z(d) @ trans_x(a) @ rot_x(alpha)
    raise InvalidValue("DH convention", f"'{convention}' is not one of {CONVENTIONS}")


def _row_values(row: DhRow, value: float) -> tuple[float, float]:
    """(d, theta) of a row with the joint variable added."""
    if row.kind == "revolute":
        return row.d, row.theta + value
    if row.kind == "prismatic":
        return row.d + value, row.theta
    return row.d, row.theta


def dh_forward_kinematics(table: DhTable, q: np.ndarray) -> np.ndarray:
    """T_world_tool (4, 4): `base @ T_01 @ T_12 @ ... @ tool`, straight from the table."""
    q = np.asarray(q, dtype=float).reshape(-1)
    if q.shape != (table.dof,):
        raise InvalidValue("configuration", f"expected {table.dof} values, got {q.size}")
    T = table.base.copy()
    k = 0
    for row in table.rows:
        value = 0.0
        if row.kind != "fixed":
            value = q[k]
            k += 1
        d, theta = _row_values(row, value)
        T = T @ dh_transform(row.a, row.alpha, d, theta, table.convention)
    return T @ table.tool


def model_from_dh(
    table: DhTable, *, link_radius: float | None = None
) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]:
    """A Pinocchio model of the table, plus collision and visual models (capsules or empty).

    Each movable row is a joint (RZ for revolute, PZ for prismatic) placed where its
    variable acts; frames `base`, `link<i>` (DH frame i, counting every row) and `tool`.
    With `link_radius` [m], a capsule joins each joint origin to the next.
    """
    model, segments = _kinematic_chain(table)
    collision = pin.GeometryModel()
    if link_radius is not None:
        if not link_radius > 0:
            raise InvalidValue("DH link_radius", f"expected a positive radius, got {link_radius}")
        for obj in _capsules(model, segments, float(link_radius)):
            collision.addGeometryObject(obj)
    return model, collision, collision.copy()


def _kinematic_chain(table: DhTable) -> tuple[pin.Model, list[tuple[int, np.ndarray]]]:
    """The joints and frames of the table, and each link segment (joint, end in its frame)."""
    model = pin.Model()
    model.name = "dh"
    names = iter(table.joint_names())
    inertia = pin.Inertia.Zero()
    base_frame = model.addFrame(pin.Frame("base", 0, 0, se3(table.base), pin.FrameType.BODY))
    parent_joint, parent_frame = 0, base_frame
    pending = table.base.copy()  # fixed transform from the parent joint frame to the next joint
    segments: list[tuple[int, np.ndarray]] = []  # (joint, segment end in that joint's frame)
    for i, row in enumerate(table.rows, start=1):
        if table.convention == "modified":
            head = rot_x(row.alpha) @ trans_x(row.a) @ rot_z(row.theta) @ trans_z(row.d)
            tail = np.eye(4)
        else:
            head = rot_z(row.theta) @ trans_z(row.d)
            tail = trans_x(row.a) @ rot_x(row.alpha)
        if row.kind == "fixed":
            pending = pending @ head @ tail
            parent_frame = model.addFrame(
                pin.Frame(f"link{i}", parent_joint, parent_frame, se3(pending), pin.FrameType.BODY)
            )
            continue
        placement = pending @ head
        if parent_joint > 0:
            segments.append((parent_joint, placement[:3, 3].copy()))
        joint_model = pin.JointModelRZ() if row.kind == "revolute" else pin.JointModelPZ()
        jid = model.addJoint(
            parent_joint,
            joint_model,
            se3(placement),
            next(names),
            np.array([100.0]),
            np.array([10.0]),
            np.array([row.lower]),
            np.array([row.upper]),
        )
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        joint_frame = model.addJointFrame(jid, parent_frame)
        parent_frame = model.addFrame(
            pin.Frame(f"link{i}", jid, joint_frame, se3(tail), pin.FrameType.BODY)
        )
        parent_joint, pending = jid, tail
    tool = pending @ table.tool
    segments.append((parent_joint, tool[:3, 3].copy()))
    model.addFrame(pin.Frame("tool", parent_joint, parent_frame, se3(tool), pin.FrameType.BODY))
    return model, segments


def _capsules(
    model: pin.Model, segments: list[tuple[int, np.ndarray]], radius: float
) -> list[pin.GeometryObject]:
    """A capsule of `radius` [m] along each non-empty link segment."""
    out = []
    for jid, end in segments:
        length = float(np.linalg.norm(end))
        if length < 1e-9:
            continue
        frame = next(
            k
            for k, f in enumerate(model.frames)
            if f.parentJoint == jid and f.type == pin.FrameType.BODY
        )
        R = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), end / length).matrix()
        out.append(
            pin.GeometryObject(
                f"{model.names[jid]}_capsule",
                jid,
                frame,
                pin.SE3(R, end / 2),
                coal.Capsule(radius, length),
            )
        )
    return out


def robot_from_dh(
    table: DhTable, name: str = "dh_robot", *, link_radius: float | None = None, group: str = "arm"
) -> Robot:
    """A `Robot` of the table; the planning group `group` is the chain from `base` to `tool`.

    Like MoveIt's setup assistant, the capsule pairs that are adjacent in the chain or
    touch at the zero configuration (clipped to the limits) are disabled.
    """
    model, collision, visual = model_from_dh(table, link_radius=link_radius)
    model.name = name
    srdf = SrdfInfo(
        groups={
            group: GroupSpec(group, joints=tuple(table.joint_names()), chains=(("base", "tool"),))
        },
        disabled_collisions=_default_disabled_pairs(model, collision),
    )
    return Robot.from_models(model, collision, visual, name=name, srdf=srdf, group=group)


def _default_disabled_pairs(model: pin.Model, collision: pin.GeometryModel) -> frozenset:
    """Link pairs adjacent in the chain or in contact at the zero configuration."""
    links = [model.frames[g.parentFrame].name for g in collision.geometryObjects]
    disabled = {frozenset((a, b)) for a, b in zip(links, links[1:], strict=False)}
    if len(links) < 3:
        return frozenset(disabled)
    gm = collision.copy()
    gm.addAllCollisionPairs()
    gd = pin.GeometryData(gm)
    q0 = np.clip(np.zeros(model.nq), model.lowerPositionLimit, model.upperPositionLimit)
    pin.computeCollisions(model, model.createData(), gm, gd, q0, False)
    for k, pair in enumerate(gm.collisionPairs):
        if gd.collisionResults[k].isCollision():
            disabled.add(frozenset((links[pair.first], links[pair.second])))
    return frozenset(disabled)


__all__ = [
    "CONVENTIONS",
    "DhRow",
    "DhTable",
    "dh_forward_kinematics",
    "dh_transform",
    "model_from_dh",
    "robot_from_dh",
]
