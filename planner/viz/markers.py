"""What goals and constraints ask to be drawn, and the tip frame's trace along a path.

Goals are drawn by their type (`planner.planning.problem.Goal`): a configuration
(`JointGoal`) as the goal ghost; a `PoseGoal`'s target frame T_world_target as a triad; a
`TSRGoal` as its region's frame and the box of its position bounds; each alternative of a
`GoalSet`. Constraints are read through documented attributes, so new types are drawn
without touching this module:

- ``constraint.frame`` (a name) or ``constraint.frame_id`` (an index): the link a
  task-space constraint acts on, drawn as a triad riding with the robot, with
  ``constraint.axis`` (3,) in that frame drawn as a line (the kept tool axis of an
  `AxisConstraint`); stacks are drawn member by member (``constraint.blocks``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.errors import InvalidValue
from planner.kinematics.kinematics import Kinematics
from planner.model.robot import Robot
from planner.planning.goals import GoalSet, PoseGoal, TSRGoal
from planner.planning.problem import Goal, JointGoal
from planner.viz._meshcat import mg
from planner.viz.meshes import MeshObject, material, rgb_int, ring_faces
from planner.viz.results import path_length, sample_path

REGION_RGBA = (1.0, 0.55, 0.1, 0.15)
TRACE_RGBA = (0.85, 0.1, 0.45, 1.0)
AXIS_RGBA = (0.1, 0.5, 1.0, 1.0)
TRACE_STEP = 0.01  # [rad] of joint motion between two points of the trace
TRACE_RADIUS = 0.004  # [m] of the trace's tube


# -- goals ------------------------------------------------------------------------------


@dataclass
class GoalMarkers:
    """What a goal asks to be drawn: a configuration (ghost), frames (triads), regions (boxes)."""

    q: np.ndarray | None = None  # (dof,) the goal configuration
    poses: list[np.ndarray] = field(default_factory=list)  # (4, 4) each, T_world_target
    regions: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)  # (T, size (3,))


def goal_markers(goal: Goal | np.ndarray | list | tuple | None) -> GoalMarkers:
    """What a goal asks to be drawn, by its type.

    A configuration (`JointGoal`, or an array) is a ghost; a `PoseGoal` its target frame
    (a triad); a `TSRGoal` its region's frame and the box of its x, y, z bounds; a
    `GoalSet` each of its alternatives.
    """
    out = GoalMarkers()
    if goal is None:
        return out
    if isinstance(goal, np.ndarray | list | tuple):
        out.q = np.asarray(goal, dtype=float).reshape(-1)
        return out
    for g in goal.alternatives if isinstance(goal, GoalSet) else (goal,):
        if isinstance(g, JointGoal):
            out.q = g.q if out.q is None else out.q
        elif isinstance(g, PoseGoal):
            out.poses.append(np.asarray(g.pose, dtype=float).reshape(4, 4))
        elif isinstance(g, TSRGoal):
            T_world_w = np.asarray(g.T_world_w, dtype=float).reshape(4, 4)
            out.regions.append(_region_box(T_world_w, g.bounds))
            out.poses.append(T_world_w)
        else:
            raise InvalidValue("goal", f"cannot draw a {type(g).__name__}")
    return out


def _region_box(T_world_w: np.ndarray, bounds: Any) -> tuple[np.ndarray, np.ndarray]:
    """(T_world_box (4, 4), size (3,) [m]) of a region's x, y, z bounds (6, 2) in its frame."""
    b = np.asarray(bounds, dtype=float).reshape(6, 2)[:3]
    T_box = T_world_w.copy()
    T_box[:3, 3] = T_world_w[:3, :3] @ b.mean(axis=1) + T_world_w[:3, 3]
    return T_box, np.maximum(b[:, 1] - b[:, 0], 0.002)


def pose_object() -> mg.Object:
    """A target frame's triad."""
    return mg.triad(0.12)


def region_object(size: np.ndarray) -> mg.Object:
    """A region's box of side lengths `size` (3,) [m], translucent."""
    return MeshObject(mg.Box(size), material(REGION_RGBA))


# -- constraints ------------------------------------------------------------------------


@dataclass(frozen=True)
class ConstraintMarker:
    """A frame a constraint acts on (a link of the robot) and the axis it keeps, if any."""

    frame: str
    axis: np.ndarray | None = None  # (3,) unit, in `frame`


def constraint_markers(constraint: Any, robot: Robot | None = None) -> list[ConstraintMarker]:
    """The frames a constraint (or each member of a stack, from `blocks`) acts on.

    Attributes read: `frame` (a frame name) or `frame_id` (a frame index of `robot`), and
    `axis` (3,) in that frame, optional. Members that name no frame are left out.
    """
    blocks = getattr(constraint, "blocks", None)
    members = [b[2] for b in blocks] if blocks else [constraint]
    out = []
    for c in members:
        frame = getattr(c, "frame", None)
        fid = getattr(c, "frame_id", None)
        if not isinstance(frame, str) and isinstance(fid, int) and robot is not None:
            frame = robot.model.frames[fid].name
        if not isinstance(frame, str):
            continue
        axis = getattr(c, "axis", None)
        if axis is not None:
            axis = np.asarray(axis, dtype=float).reshape(3)
            norm = float(np.linalg.norm(axis))
            axis = axis / norm if norm > 0 else None
        out.append(ConstraintMarker(frame, axis))
    return out


def constraint_objects(marker: ConstraintMarker) -> dict[str, mg.Object]:
    """The objects of a constraint's frame, by node name: its triad and its kept axis, if any."""
    out = {"triad": mg.triad(0.1)}
    if marker.axis is not None:
        line = np.stack([-0.25 * marker.axis, 0.25 * marker.axis]).T.astype(np.float32)
        line_material = mg.LineBasicMaterial(color=rgb_int(AXIS_RGBA))
        out["axis"] = mg.Line(mg.PointsGeometry(line), line_material)
    return out


# -- the trace --------------------------------------------------------------------------


def trace_points(robot: Robot, path: np.ndarray, tip_frame: str) -> np.ndarray:
    """World positions (M, 3) of `tip_frame` along `path` (N, dof), every `TRACE_STEP` or so."""
    count = max(2, int(math.ceil(path_length(robot, path) / TRACE_STEP)) + 1)
    tip = robot.frame_id(tip_frame)
    kin = Kinematics(robot)
    return np.array([kin.frame_pose(q, tip)[:3, 3] for q in sample_path(robot, path, count)])


def trace_object(points: np.ndarray) -> mg.Object | None:
    """The trace through `points` (M, 3) as a thin tube (None if it does not move)."""
    tube = _tube(points, TRACE_RADIUS)
    return MeshObject(tube, material(TRACE_RGBA)) if tube is not None else None


def _tube(points: np.ndarray, radius: float, sides: int = 8) -> mg.TriangularMeshGeometry | None:
    """A tube of `radius` [m] along a polyline (M, 3): a line that WebGL draws wider than 1 px."""
    keep = np.r_[True, np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-6]
    p = points[keep]
    if len(p) < 2:
        return None
    tangents = np.gradient(p, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    normal = np.cross(tangents[0], [0.0, 0.0, 1.0])
    if np.linalg.norm(normal) < 1e-6:
        normal = np.cross(tangents[0], [1.0, 0.0, 0.0])
    rings = []
    phi = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    cos, sin = np.cos(phi), np.sin(phi)
    for point, t in zip(p, tangents, strict=True):
        normal = normal - t * (normal @ t)  # parallel transport of the ring's frame
        normal /= np.linalg.norm(normal)
        binormal = np.cross(t, normal)
        rings.append(point + radius * (np.outer(cos, normal) + np.outer(sin, binormal)))
    return mg.TriangularMeshGeometry(np.concatenate(rings), ring_faces(len(p), sides))


__all__ = [
    "ConstraintMarker",
    "GoalMarkers",
    "constraint_markers",
    "constraint_objects",
    "goal_markers",
    "pose_object",
    "region_object",
    "trace_object",
    "trace_points",
]
