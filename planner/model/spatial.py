"""Spatial helpers: homogeneous transforms from positions, quaternions and roll-pitch-yaw angles.

Conventions: T (4, 4) maps frame coordinates to world coordinates (`T_world_frame`);
quaternions are (x, y, z, w), as in ROS messages; roll-pitch-yaw is the URDF's fixed-axis
x-y-z convention.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from planner.errors import InvalidValue


def pose_from_xyz_quat(xyz, quat_xyzw) -> np.ndarray:
    """T (4, 4) from a position and a unit quaternion (x, y, z, w), normalised here."""
    x, y, z, w = (float(v) for v in quat_xyzw)
    n = np.sqrt(x * x + y * y + z * z + w * w)
    if not np.isfinite(n) or n < 1e-9:
        raise InvalidValue("pose", f"quaternion {list(quat_xyzw)} has no direction")
    x, y, z, w = x / n, y / n, z / n, w / n
    T = np.eye(4)
    T[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    T[:3, 3] = [float(v) for v in xyz]
    return T


def pose_from_xyz_rpy(xyz, rpy) -> np.ndarray:
    """T (4, 4) from a position and roll-pitch-yaw angles [rad] (URDF convention)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    T = np.eye(4)
    T[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    T[:3, 3] = [float(v) for v in xyz]
    return T


def quat_xyzw_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of a rotation matrix, w >= 0."""
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s, (R[1, 0] - R[0, 1]) / s]
    xyzw = np.array(q)
    xyzw /= np.linalg.norm(xyzw)
    return -xyzw if xyzw[3] < 0 else xyzw


def rotation_angle(R: np.ndarray) -> float:
    """Angle [rad] of a rotation matrix, in [0, pi]."""
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))


def skew(v: np.ndarray) -> np.ndarray:
    """The cross-product matrix (3, 3): `skew(a) @ b == a x b`."""
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def se3(T: np.ndarray) -> pin.SE3:
    """A Pinocchio SE3 holding copies of a transform's rotation and translation."""
    T = np.asarray(T, dtype=float)
    return pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())


__all__ = [
    "pose_from_xyz_quat",
    "pose_from_xyz_rpy",
    "quat_xyzw_from_matrix",
    "rotation_angle",
    "se3",
    "skew",
]
