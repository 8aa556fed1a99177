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

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from planner.errors import InvalidValue
from planner.model.spatial import rotation_angle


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
        return dp, rotation_angle(self.pose[:3, :3].T @ T_world_frame[:3, :3])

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


TSR_AXES = ("x", "y", "z", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class TSRGoal:
    """A Task Space Region for frame `frame` (Berenson et al. 2011)."""

    frame: str
    T_world_w: np.ndarray  # (4, 4) the TSR frame
    bounds: np.ndarray  # (6, 2) [lower, upper] of x, y, z [m], roll, pitch, yaw [rad] of T_w
    # (4, 4) offset of the frame in the TSR (identity by default, also when given None)
    T_w_e: np.ndarray = field(default_factory=lambda: np.eye(4))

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
