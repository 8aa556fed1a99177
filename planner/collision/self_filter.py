"""Self filtering of sensed occupancy: drop the voxels that lie on the robot at its start state.

A camera that sees the arm reports the arm as an obstacle; without this every start state
would be in collision. As MoveIt's self filter does with points, every voxel within
`padding` of the robot's collision geometry (attached bodies and padding included) at the
start state is removed. Voxels are tested as their circumscribed balls against each
link's convex hull (a mesh's own triangles would keep a voxel lying inside the link, which
the checker then cannot see at the start but which traps the arm), so no voxel that is
kept comes closer than `padding` to the robot there.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

from planner.collision.shapes import local_box
from planner.model.robot import Robot

DEFAULT_PADDING = 0.03  # [m] as MoveIt's sensor configurations use (`padding_offset`)


def _box_candidates(
    local: np.ndarray, geometry: coal.CollisionGeometry, reach: float
) -> np.ndarray:
    """Indices of the points (in the geometry's frame) within `reach` of its local box."""
    lo, hi = local_box(geometry)
    lo, hi = lo - reach, hi + reach
    return np.flatnonzero(np.all((local >= lo) & (local <= hi), axis=1))


def self_filter(
    robot: Robot,
    q: np.ndarray,
    centres: np.ndarray,
    resolution: float,
    padding: float = DEFAULT_PADDING,
) -> np.ndarray:
    """Mask (N,) of the voxels at `centres` (N, 3) to keep: False where they touch the robot.

    A voxel goes if its circumscribed ball comes within `padding` [m] (plus the geometry's
    own margin) of any collision geometry of `robot` at configuration `q` (dof,).
    """
    centres = np.asarray(centres, dtype=float)
    keep = np.ones(len(centres), dtype=bool)
    model, gm = robot.model, robot.collision_model
    data, gd = model.createData(), pin.GeometryData(gm)
    pin.forwardKinematics(model, data, robot.space.q_pin(np.asarray(q, dtype=float)))
    pin.updateGeometryPlacements(model, data, gm, gd)
    voxel = 0.5 * np.sqrt(3.0) * float(resolution)
    request = coal.CollisionRequest()
    hulls = robot.collision_hulls  # solids: a voxel inside a link is on it
    for i, g in enumerate(gm.geometryObjects):
        M = gd.oMg[i]
        reach = float(padding) + voxel + float(robot.geometry_margins[i])
        local = (centres - M.translation) @ M.rotation  # R^T (c - t), row by row
        probe = coal.Sphere(reach)
        T_geometry = coal.Transform3s(M.rotation, M.translation)
        hull = hulls[i]
        for k in _box_candidates(local, g.geometry, reach):
            if not keep[k]:
                continue
            T_probe = coal.Transform3s(np.eye(3), centres[k])
            if coal.collide(probe, T_probe, hull, T_geometry, request, coal.CollisionResult()):
                keep[k] = False
    return keep


__all__ = ["DEFAULT_PADDING", "self_filter"]
