"""A point fixed to a frame, in world coordinates, and its Jacobian (the position constraints)."""

from __future__ import annotations

import numpy as np

from planner.kinematics.kinematics import Kinematics


def frame_point(kin: Kinematics, frame_id: int, offset: np.ndarray) -> np.ndarray:
    """World position (3,) of the point `offset` (frame coordinates) of the frame."""
    M = kin.placement(frame_id)
    return M.translation + M.rotation @ offset


def frame_point_jacobian(kin: Kinematics, frame_id: int, offset: np.ndarray) -> np.ndarray:
    """(3, nv) Jacobian of that point, world axes."""
    return kin.point_jacobian(frame_id, frame_point(kin, frame_id, offset))
