"""The serial chain from the world to one frame, as arrays for compiled forward kinematics.

A frame's pose depends only on the joints that support it (Pinocchio's `model.supports`
of its parent joint). `Chain.of(robot, frame)` lists them root first: each joint's fixed
placement in its parent (rotation and translation), its axis in its own frame, its kind
(revolute or prismatic; continuous joints are revolute with a free angle) and its index
in the planning vector, then the frame's fixed placement in the last joint.

`chain_pose` and `chain_pose_jacobian` are the compiled FK of that chain: the frame's
world rotation and position and, with the Jacobian, the geometric Jacobian (6, dof) of the
frame origin in world axes (Pinocchio's LOCAL_WORLD_ALIGNED): column i of a revolute
joint is [z_i x (p - o_i); z_i], of a prismatic one [z_i; 0] (Siciliano et al. 2009,
"Robotics: Modelling, Planning and Control", section 3.1). Joints off the chain have zero
columns. Tests compare both against Pinocchio and finite differences.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.collision.jit import compiled
from planner.model.robot import Robot, joint_axis

REVOLUTE = 0
PRISMATIC = 1


@dataclass(frozen=True)
class Chain:
    """The joints that move one frame, root first, as kernel arrays."""

    frame: str
    frame_id: int
    dof: int  # of the planning vector (columns of the Jacobian)
    joints: np.ndarray  # (k, 15) float: placement rotation (9, row-major), translation, axis
    kinds: np.ndarray  # (k, 2) int64: REVOLUTE or PRISMATIC, index in the planning vector
    tip: np.ndarray  # (12,) the frame in its parent joint: rotation (9, row-major), translation

    @classmethod
    def of(cls, robot: Robot, frame: str | int) -> Chain:
        """The chain of `frame` (a name or a frame index) of `robot`'s planning model."""
        model = robot.model
        fid = frame if isinstance(frame, int) else robot.frame_id(frame)
        f = model.frames[fid]
        index = {model.getJointId(j.name): i for i, j in enumerate(robot.joints)}
        ids = [j for j in model.supports[f.parentJoint] if j > 0]
        joints = np.zeros((len(ids), 15))
        kinds = np.zeros((len(ids), 2), dtype=np.int64)
        for r, j in enumerate(ids):
            M = model.jointPlacements[j]
            jm = model.joints[j]
            joints[r, :9] = M.rotation.reshape(-1)
            joints[r, 9:12] = M.translation
            joints[r, 12:15] = joint_axis(jm)
            prismatic = jm.shortname().startswith("JointModelP")
            kinds[r] = (PRISMATIC if prismatic else REVOLUTE, index[j])
        tip = np.concatenate([f.placement.rotation.reshape(-1), f.placement.translation])
        return cls(f.name, fid, robot.dof, joints, kinds, tip)


@compiled(inline="always")
def _rotate(R, t, ax, ay, az, angle):  # pragma: no cover - compiled
    """R <- R * Rot(axis, angle) in place (Rodrigues), t untouched."""
    c, s = np.cos(angle), np.sin(angle)
    v = 1.0 - c
    m00 = c + ax * ax * v
    m01 = ax * ay * v - az * s
    m02 = ax * az * v + ay * s
    m10 = ay * ax * v + az * s
    m11 = c + ay * ay * v
    m12 = ay * az * v - ax * s
    m20 = az * ax * v - ay * s
    m21 = az * ay * v + ax * s
    m22 = c + az * az * v
    for a in range(3):
        r0, r1, r2 = R[a, 0], R[a, 1], R[a, 2]
        R[a, 0] = r0 * m00 + r1 * m10 + r2 * m20
        R[a, 1] = r0 * m01 + r1 * m11 + r2 * m21
        R[a, 2] = r0 * m02 + r1 * m12 + r2 * m22


@compiled(inline="always")
def _place(R, t, P, o):  # pragma: no cover - compiled
    """(R, t) <- (R, t) * (P[o:o+9], P[o+9:o+12]) in place."""
    t0 = t[0] + R[0, 0] * P[o + 9] + R[0, 1] * P[o + 10] + R[0, 2] * P[o + 11]
    t1 = t[1] + R[1, 0] * P[o + 9] + R[1, 1] * P[o + 10] + R[1, 2] * P[o + 11]
    t2 = t[2] + R[2, 0] * P[o + 9] + R[2, 1] * P[o + 10] + R[2, 2] * P[o + 11]
    t[0], t[1], t[2] = t0, t1, t2
    for a in range(3):
        r0, r1, r2 = R[a, 0], R[a, 1], R[a, 2]
        R[a, 0] = r0 * P[o] + r1 * P[o + 3] + r2 * P[o + 6]
        R[a, 1] = r0 * P[o + 1] + r1 * P[o + 4] + r2 * P[o + 7]
        R[a, 2] = r0 * P[o + 2] + r1 * P[o + 5] + r2 * P[o + 8]


@compiled
def chain_pose(q, joints, kinds, tip, R, p):  # pragma: no cover - compiled
    """The frame's world rotation R (3, 3) and position p (3,) at q (dof,), written in place."""
    for a in range(3):
        p[a] = 0.0
        for b in range(3):
            R[a, b] = 1.0 if a == b else 0.0
    for j in range(joints.shape[0]):
        P = joints[j]
        _place(R, p, P, 0)
        ax, ay, az = P[12], P[13], P[14]
        if kinds[j, 0] == REVOLUTE:
            _rotate(R, p, ax, ay, az, q[kinds[j, 1]])
        else:
            d = q[kinds[j, 1]]
            for a in range(3):
                p[a] += d * (R[a, 0] * ax + R[a, 1] * ay + R[a, 2] * az)
    _place(R, p, tip, 0)


@compiled
def chain_pose_jacobian(q, joints, kinds, tip, R, p, J, axes):  # pragma: no cover - compiled
    """`chain_pose` and the world-aligned Jacobian J (6, dof) of the frame origin, in place.

    `axes` (k, 6) is scratch: each joint's world axis and origin.
    """
    for a in range(3):
        p[a] = 0.0
        for b in range(3):
            R[a, b] = 1.0 if a == b else 0.0
    k = joints.shape[0]
    for j in range(k):
        P = joints[j]
        _place(R, p, P, 0)
        ax, ay, az = P[12], P[13], P[14]
        for a in range(3):
            axes[j, a] = R[a, 0] * ax + R[a, 1] * ay + R[a, 2] * az
            axes[j, 3 + a] = p[a]
        if kinds[j, 0] == REVOLUTE:
            _rotate(R, p, ax, ay, az, q[kinds[j, 1]])
        else:
            d = q[kinds[j, 1]]
            for a in range(3):
                p[a] += d * axes[j, a]
    _place(R, p, tip, 0)
    for r in range(6):
        for c in range(J.shape[1]):
            J[r, c] = 0.0
    for j in range(k):
        c = kinds[j, 1]
        zx, zy, zz = axes[j, 0], axes[j, 1], axes[j, 2]
        if kinds[j, 0] == REVOLUTE:
            rx, ry, rz = p[0] - axes[j, 3], p[1] - axes[j, 4], p[2] - axes[j, 5]
            J[0, c] += zy * rz - zz * ry
            J[1, c] += zz * rx - zx * rz
            J[2, c] += zx * ry - zy * rx
            J[3, c] += zx
            J[4, c] += zy
            J[5, c] += zz
        else:
            J[0, c] += zx
            J[1, c] += zy
            J[2, c] += zz


def pose(chain: Chain, q: np.ndarray) -> np.ndarray:
    """T_world_frame (4, 4) at q (dof,), by the compiled chain FK."""
    R, p = np.empty((3, 3)), np.empty(3)
    chain_pose(np.asarray(q, dtype=float), chain.joints, chain.kinds, chain.tip, R, p)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def pose_jacobian(chain: Chain, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """T_world_frame (4, 4) and the world-aligned frame Jacobian (6, dof) at q."""
    R, p = np.empty((3, 3)), np.empty(3)
    J = np.empty((6, chain.dof))
    axes = np.empty((chain.joints.shape[0], 6))
    q = np.asarray(q, dtype=float)
    chain_pose_jacobian(q, chain.joints, chain.kinds, chain.tip, R, p, J, axes)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T, J


__all__ = [
    "PRISMATIC",
    "REVOLUTE",
    "Chain",
    "chain_pose",
    "chain_pose_jacobian",
    "pose",
    "pose_jacobian",
]
