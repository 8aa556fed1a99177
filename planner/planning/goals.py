"""Pose goals: a frame pose with tolerances, a Task Space Region, or a list of alternatives.

A `PoseGoal` asks for frame `frame` at `pose` (T_world_target, 4x4) within
`position_tolerance` [m] and `orientation_tolerance` [rad] (the angle of the rotation
between the two frames; `inf` for a position-only goal).

A `TSRGoal` is a Task Space Region (Berenson, Srinivasa and Kuffner, "Task Space
Regions", IJRR 2011): the frame's pose T_world_frame = T_world_w . T_w . T_w_e with
T_w inside the 6-D box `bounds` (x, y, z [m], roll, pitch, yaw [rad] of T_w, in the TSR
frame w). `GoalSet` holds alternatives: reaching any one of them is success.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from planner.errors import InvalidValue, MissingKey
from planner.world.geometry import pose_from_xyz_quat, pose_from_xyz_rpy
from planner.io.moveit import read_ros_pose
from planner.model.robot import Robot
from planner.io.yamlio import check_keys, numbers


def _rotation_angle(R: np.ndarray) -> float:
    """Angle [rad] of a rotation matrix."""
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))


@dataclass(frozen=True)
class PoseGoal:
    """Frame `frame` at `pose` (4, 4) within the tolerances."""

    frame: str
    pose: np.ndarray
    position_tolerance: float = 1e-3  # [m]
    orientation_tolerance: float = 1e-2  # [rad]; inf: position only

    def __post_init__(self):
        T = np.asarray(self.pose, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise InvalidValue(
                f"pose goal for '{self.frame}'", "pose must be a finite 4x4 transform"
            )
        R = T[:3, :3]
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-6):
            raise InvalidValue(f"pose goal for '{self.frame}'", "rotation is not orthonormal")
        for name in ("position_tolerance", "orientation_tolerance"):
            v = getattr(self, name)
            if not v > 0:
                raise InvalidValue(
                    f"pose goal for '{self.frame}'", f"{name} must be positive, got {v}"
                )
        object.__setattr__(self, "pose", T)

    @property
    def position_only(self) -> bool:
        """True if the orientation is free."""
        return bool(np.isinf(self.orientation_tolerance))

    def errors(self, T_world_frame: np.ndarray) -> tuple[float, float]:
        """(position error [m], orientation error [rad]) of a frame pose against the target."""
        dp = float(np.linalg.norm(T_world_frame[:3, 3] - self.pose[:3, 3]))
        if self.position_only:
            return dp, 0.0
        return dp, _rotation_angle(self.pose[:3, :3].T @ T_world_frame[:3, :3])

    def satisfied_by(self, T_world_frame: np.ndarray) -> bool:
        """True if the frame pose is within both tolerances."""
        dp, dr = self.errors(T_world_frame)
        return dp <= self.position_tolerance and dr <= self.orientation_tolerance

    def distance(self, T_world_frame: np.ndarray) -> float:
        """How far outside the tolerances, 0 inside ([m] + 0.1 m/rad x [rad])."""
        dp, dr = self.errors(T_world_frame)
        return max(dp - self.position_tolerance, 0.0) + 0.1 * max(
            dr - self.orientation_tolerance, 0.0
        )

    def sample_pose(self, rng: np.random.Generator) -> np.ndarray:
        """The target pose (IK aims at the centre of the tolerance region)."""
        return self.pose

    def __repr__(self) -> str:
        p = np.round(self.pose[:3, 3], 4).tolist()
        tol = (self.position_tolerance, self.orientation_tolerance)
        return f"PoseGoal({self.frame!r}, xyz={p}, tol={tol})"


_TSR_AXES = ("x", "y", "z", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class TSRGoal:
    """A Task Space Region for frame `frame` (Berenson et al. 2011)."""

    frame: str
    T_world_w: np.ndarray  # (4, 4) the TSR frame
    bounds: np.ndarray  # (6, 2) [lower, upper] of x, y, z [m], roll, pitch, yaw [rad] of T_w
    T_w_e: np.ndarray = None  # (4, 4) offset of the frame in the TSR (identity by default)

    def __post_init__(self):
        b = np.asarray(self.bounds, dtype=float)
        if b.shape != (6, 2) or np.any(b[:, 0] > b[:, 1]) or not np.all(np.isfinite(b)):
            raise InvalidValue(
                f"TSR for '{self.frame}'", "bounds must be 6 [lower, upper] pairs, lower <= upper"
            )
        if np.any(np.abs(b[3:]) > np.pi + 1e-9):
            raise InvalidValue(f"TSR for '{self.frame}'", "angle bounds must lie in [-pi, pi]")
        object.__setattr__(self, "bounds", b)
        object.__setattr__(self, "T_world_w", np.asarray(self.T_world_w, dtype=float))
        Twe = np.eye(4) if self.T_w_e is None else np.asarray(self.T_w_e, dtype=float)
        object.__setattr__(self, "T_w_e", Twe)

    @property
    def position_only(self) -> bool:
        """A TSR constrains the orientation unless its angle bounds span everything."""
        return bool(
            np.all(self.bounds[3:, 0] <= -np.pi + 1e-9)
            and np.all(self.bounds[3:, 1] >= np.pi - 1e-9)
        )

    def _displacement(self, T_world_frame: np.ndarray) -> np.ndarray:
        """The frame's pose in the TSR as (x, y, z, roll, pitch, yaw)."""
        Tw = np.linalg.inv(self.T_world_w) @ T_world_frame @ np.linalg.inv(self.T_w_e)
        rpy = pin.rpy.matrixToRpy(Tw[:3, :3])
        return np.concatenate([Tw[:3, 3], rpy])

    def distance(self, T_world_frame: np.ndarray) -> float:
        """How far outside the bounds ([m] + 0.1 m/rad x [rad]), 0 inside."""
        d = self._displacement(T_world_frame)
        below = np.maximum(self.bounds[:, 0] - d, 0.0)
        above = np.maximum(d - self.bounds[:, 1], 0.0)
        out = below + above
        return float(np.linalg.norm(out[:3]) + 0.1 * np.linalg.norm(out[3:]))

    def satisfied_by(self, T_world_frame: np.ndarray, tol: float = 1e-6) -> bool:
        """True if the frame pose lies inside the region."""
        return self.distance(T_world_frame) <= tol

    def sample_pose(self, rng: np.random.Generator) -> np.ndarray:
        """A pose drawn uniformly in the region's box."""
        d = rng.uniform(self.bounds[:, 0], self.bounds[:, 1])
        Tw = np.eye(4)
        Tw[:3, :3] = pin.rpy.rpyToMatrix(*d[3:])
        Tw[:3, 3] = d[:3]
        return self.T_world_w @ Tw @ self.T_w_e


@dataclass(frozen=True)
class GoalSet:
    """Alternative goals: reaching any one of them is success."""

    alternatives: tuple[PoseGoal | TSRGoal, ...]

    def __post_init__(self):
        if not self.alternatives:
            raise InvalidValue("goal alternatives", "need at least one goal")
        object.__setattr__(self, "alternatives", tuple(self.alternatives))
        frames = {g.frame for g in self.alternatives}
        if len(frames) != 1:
            raise InvalidValue(
                "goal alternatives", f"all alternatives must use one frame, got {sorted(frames)}"
            )

    @property
    def frame(self) -> str:
        """The frame every alternative constrains."""
        return self.alternatives[0].frame


TaskGoal = PoseGoal | TSRGoal | GoalSet


def goal_alternatives(goal: TaskGoal) -> tuple[PoseGoal | TSRGoal, ...]:
    """The alternatives of a goal (a single goal is its own only alternative)."""
    return goal.alternatives if isinstance(goal, GoalSet) else (goal,)


# -- reading goals -------------------------------------------------------------------

_POSE_KEYS = {"frame", "xyz", "rpy", "quat", "position_tolerance", "orientation_tolerance"}
_TSR_KEYS = {"frame", "reference", "offset", "bounds"}


def _numbers(v: Any, n: int, where: str) -> list[float]:
    return numbers(v, n, where).tolist()


def _frame(robot: Robot, d: Mapping[str, Any], where: str) -> str:
    if "frame" not in d:
        raise MissingKey("frame", where)
    frame = str(d["frame"])
    robot.frame_id(frame)  # raises FrameNotFound listing the links
    return frame


def _pose_spec(d: Mapping[str, Any] | None, where: str) -> np.ndarray:
    if d is None:
        return np.eye(4)
    check_keys(d, {"xyz", "rpy", "quat"}, where)
    xyz = _numbers(d.get("xyz", [0, 0, 0]), 3, f"{where}.xyz")
    if "quat" in d:
        return pose_from_xyz_quat(xyz, _numbers(d["quat"], 4, f"{where}.quat"))
    return pose_from_xyz_rpy(xyz, _numbers(d.get("rpy", [0, 0, 0]), 3, f"{where}.rpy"))


def _pose_goal(robot: Robot, d: Mapping[str, Any], where: str) -> PoseGoal:
    check_keys(d, _POSE_KEYS, where)
    frame = _frame(robot, d, where)
    if "xyz" not in d:
        raise MissingKey("xyz", where)
    if "rpy" in d and "quat" in d:
        raise InvalidValue(where, "give either rpy or quat, not both")
    position_only = "rpy" not in d and "quat" not in d
    T = _pose_spec({k: d[k] for k in ("xyz", "rpy", "quat") if k in d}, where)
    ptol = float(d.get("position_tolerance", 1e-3))
    otol = float(d.get("orientation_tolerance", np.inf if position_only else 1e-2))
    return PoseGoal(frame, T, ptol, otol)


def _tsr_goal(robot: Robot, d: Mapping[str, Any], where: str) -> TSRGoal:
    check_keys(d, _TSR_KEYS, where)
    frame = _frame(robot, d, where)
    bounds = np.zeros((6, 2))
    b = d.get("bounds") or {}
    check_keys(b, set(_TSR_AXES), f"{where}.bounds")
    for i, axis in enumerate(_TSR_AXES):
        if axis in b:
            bounds[i] = _numbers(b[axis], 2, f"{where}.bounds.{axis}")
    return TSRGoal(
        frame,
        _pose_spec(d.get("reference"), f"{where}.reference"),
        bounds,
        _pose_spec(d.get("offset"), f"{where}.offset"),
    )


def _one_goal(robot: Robot, d: Any, where: str) -> PoseGoal | TSRGoal:
    if not isinstance(d, Mapping):
        raise InvalidValue(where, f"expected a mapping, got {d!r}")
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
