"""The geometric Jacobian, point Jacobians, finite differences and manipulability indices.

Pinocchio computes frame Jacobians (`Kinematics.frame_jacobian`); `geometric_jacobian` builds
the same matrix column by column from the joint axes: for a revolute joint
`[z_i x (p_e - p_i); z_i]`, for a prismatic one `[z_i; 0]`, with `z_i` the joint axis and
`p_i` a point on it, both in world coordinates (Siciliano et al., "Robotics: Modelling,
Planning and Control", 2009, Sec. 3.1). Rows are `[v; w]`, the linear velocity of the
frame origin over the angular velocity. The two implementations share only forward
kinematics, so each checks the other.

Manipulability indices: Yoshikawa's measure `sqrt(det(J J^T)) = prod(sigma_i)`
(Yoshikawa, "Manipulability of robotic mechanisms", IJRR 1985), the condition number
`sigma_max / sigma_min`, its inverse the isotropy, and the smallest singular value.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np
import pinocchio as pin

from planner.errors import InvalidValue
from planner.kinematics.kinematics import Kinematics, Reference, reference_frame
from planner.model.robot import joint_axis


def _express(J_aligned: np.ndarray, oMf: pin.SE3, reference: str) -> np.ndarray:
    """A [v; w] Jacobian in world axes at the frame origin, re-expressed in `reference`."""
    if reference == "local_world_aligned":
        return J_aligned
    if reference == "local":
        R = oMf.rotation
        return np.vstack([R.T @ J_aligned[:3], R.T @ J_aligned[3:]])
    # world: the spatial velocity at the world origin, v_0 = v_p + p x w
    p = oMf.translation
    return np.vstack([J_aligned[:3] + np.cross(p, J_aligned[3:].T).T, J_aligned[3:]])


def geometric_jacobian(
    kin: Kinematics, q: np.ndarray, frame: str | int, reference: Reference = "local_world_aligned"
) -> np.ndarray:
    """The geometric Jacobian (6, dof) of `frame` at `q`, built from the joint axes.

    Column i is `[z_i x (p_e - p_i); z_i]` for a revolute (or continuous) joint and
    `[z_i; 0]` for a prismatic one; joints that do not move the frame give zero columns.
    `reference` as in `Kinematics.frame_jacobian`.
    """
    reference_frame(reference)
    robot, model = kin.robot, kin.model
    fid = kin.frame(frame)
    kin.update(q)
    oMf = kin.placement(fid)
    p_e = oMf.translation
    supports = set(model.supports[model.frames[fid].parentJoint])
    J = np.zeros((6, robot.dof))
    for i, joint in enumerate(robot.joints):
        jid = model.getJointId(joint.name)
        if jid not in supports:
            continue
        oMi = kin.joint_placement(jid)
        z = oMi.rotation @ joint_axis(model.joints[jid])
        if joint.kind == "prismatic":
            J[:3, i] = z
        else:
            J[:3, i] = np.cross(z, p_e - oMi.translation)
            J[3:, i] = z
    return _express(J, oMf, reference)


def finite_difference_jacobian(
    kin: Kinematics,
    q: np.ndarray,
    frame: str | int,
    reference: Reference = "local_world_aligned",
    *,
    step: float = 1e-6,  # [rad] or [m]
) -> np.ndarray:
    """Central finite differences of forward kinematics (6, dof): the independent truth.

    Configurations are perturbed on the manifold (`pin.integrate`, right for continuous
    joints too). Linear rows differentiate the frame origin; angular rows are `log3` of
    the rotation between the two perturbed poses, over `2 * step`.
    """
    reference_frame(reference)
    robot, model = kin.robot, kin.model
    fid = kin.frame(frame)
    data = model.createData()  # its own: the truth shares nothing with what it checks
    qp = robot.space.q_pin(np.asarray(q, dtype=float))

    def placement(dv: np.ndarray) -> pin.SE3:
        pin.framesForwardKinematics(model, data, pin.integrate(model, qp, dv))
        return pin.SE3(data.oMf[fid])

    J = np.zeros((6, robot.dof))
    for i in range(robot.dof):
        dv = np.zeros(model.nv)
        dv[i] = step
        Tp, Tm = placement(dv), placement(-dv)
        J[:3, i] = (Tp.translation - Tm.translation) / (2 * step)
        J[3:, i] = pin.log3(Tp.rotation @ Tm.rotation.T) / (2 * step)
    return _express(J, placement(np.zeros(model.nv)), reference)


# -- manipulability indices ---------------------------------------------------------------


@dataclass(frozen=True)
class Manipulability:
    """The manipulability indices of one Jacobian."""

    yoshikawa: float  # sqrt(det(J J^T)) = product of the singular values
    condition_number: float  # sigma_max / sigma_min (inf at a singularity)
    min_singular_value: float  # distance to the nearest singularity, in task units
    isotropy: float  # sigma_min / sigma_max, in [0, 1]; 1 is isotropic


def _matrix(J: np.ndarray) -> np.ndarray:
    J = np.asarray(J, dtype=float)
    if J.ndim != 2 or J.shape[0] > J.shape[1] or J.size == 0:
        raise InvalidValue(
            "Jacobian", f"expected a wide or square (m, n) matrix, got shape {J.shape}"
        )
    return J


def singular_values(J: np.ndarray) -> np.ndarray:
    """Singular values (m,) of an (m, n) Jacobian, m <= n, in decreasing order."""
    return np.linalg.svd(_matrix(J), compute_uv=False)


def yoshikawa(J: np.ndarray) -> float:
    """Yoshikawa's manipulability `sqrt(det(J J^T))` (Yoshikawa 1985)."""
    return float(np.prod(singular_values(J)))


def condition_number(J: np.ndarray) -> float:
    """`sigma_max / sigma_min`; inf at a singularity."""
    s = singular_values(J)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


def min_singular_value(J: np.ndarray) -> float:
    """The smallest singular value: how far the Jacobian is from losing rank."""
    return float(singular_values(J)[-1])


def isotropy(J: np.ndarray) -> float:
    """`sigma_min / sigma_max` in [0, 1], the inverse condition number."""
    s = singular_values(J)
    return float(s[-1] / s[0]) if s[0] > 0 else 0.0


def sub_manipulator_manipulability(J: np.ndarray) -> float:
    """`mu' = sum_i sqrt(det(J_i J_i^T))` over the non-redundant sub-manipulators.

    Each `J_i` keeps m of the n columns (one square sub-manipulator per choice of m
    joints), so `mu'` is large only if every such sub-arm stays away from singularity.
    """
    J = _matrix(J)
    m, n = J.shape
    return float(sum(abs(np.linalg.det(J[:, list(c)])) for c in combinations(range(n), m)))


def manipulability(J: np.ndarray) -> Manipulability:
    """All four indices from one SVD."""
    s = singular_values(J)
    smin, smax = float(s[-1]), float(s[0])
    return Manipulability(
        yoshikawa=float(np.prod(s)),
        condition_number=smax / smin if smin > 0 else float("inf"),
        min_singular_value=smin,
        isotropy=smin / smax if smax > 0 else 0.0,
    )


__all__ = [
    "Manipulability",
    "condition_number",
    "finite_difference_jacobian",
    "geometric_jacobian",
    "isotropy",
    "manipulability",
    "min_singular_value",
    "singular_values",
    "sub_manipulator_manipulability",
    "yoshikawa",
]
