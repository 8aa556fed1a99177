"""Forward kinematics and Jacobians of one robot, owning its own Pinocchio `Data`.

Every kinematic quantity the library computes (poses, frame and point Jacobians) goes
through a `Kinematics` object: the IK solver, null-space motion, goal sampling, the
constraints and the viewer each hold one, so none disturbs another's data. One update
runs forward kinematics and the joint Jacobians together (about 0.4 us more than FK
alone), so an error and a Jacobian at one configuration share a single pass.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import pinocchio as pin

from planner.errors import InvalidValue
from planner.model.robot import Robot
from planner.model.spatial import skew

Reference = Literal["world", "local", "local_world_aligned"]
REFERENCES: dict[str, pin.ReferenceFrame] = {
    "world": pin.ReferenceFrame.WORLD,
    "local": pin.ReferenceFrame.LOCAL,
    "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
}
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def reference_frame(reference: str) -> pin.ReferenceFrame:
    """Pinocchio's reference frame of a name; raise on an unknown one."""
    if reference not in REFERENCES:
        raise InvalidValue("reference", f"'{reference}' is not one of {', '.join(REFERENCES)}")
    return REFERENCES[reference]


class Kinematics:
    """Frame placements and joint Jacobians of the last configuration asked for."""

    def __init__(self, robot: Robot):
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self._q = np.full(robot.dof, np.nan)
        self._q_pin = robot.space.q_pin

    def __repr__(self) -> str:
        return f"Kinematics({self.robot.name!r})"

    def update(self, q: np.ndarray) -> None:
        """Run FK, frame placements and joint Jacobians for `q` (dof,).

        Always: Pinocchio's pass (about 1.3 us for a 7-joint arm) costs less than
        comparing `q` with the last one to skip it (1.7 us).
        """
        pin.computeJointJacobians(self.model, self.data, self._q_pin(q))
        pin.updateFramePlacements(self.model, self.data)
        self._q[:] = q

    def invalidate(self) -> None:
        """Forget the last configuration (`q` reads NaN), after writing into `data` directly."""
        self._q[:] = np.nan

    @property
    def q(self) -> np.ndarray:
        """The configuration (dof,) of the last update."""
        return self._q

    def frame(self, frame: str | int) -> int:
        """A frame index from a name or an index."""
        return frame if isinstance(frame, int) else self.robot.frame_id(frame)

    # -- at the last update ------------------------------------------------------------

    def placement(self, frame_id: int) -> pin.SE3:
        """T_world_frame (a reference into the data: copy it to keep it)."""
        return self.data.oMf[frame_id]

    def joint_placement(self, joint_id: int) -> pin.SE3:
        """T_world_joint of a Pinocchio joint (a reference into the data)."""
        return self.data.oMi[joint_id]

    def jacobian(self, frame_id: int, reference: pin.ReferenceFrame = _LWA) -> np.ndarray:
        """(6, nv) frame Jacobian [v; w]; default: frame origin velocity, world axes."""
        return pin.getFrameJacobian(self.model, self.data, frame_id, reference)

    def point_jacobian(self, frame_id: int, point_world: np.ndarray) -> np.ndarray:
        """(3, nv) Jacobian of a point fixed to the frame, given in world coordinates."""
        J = self.jacobian(frame_id)
        r = point_world - self.data.oMf[frame_id].translation
        return J[:3] - skew(r) @ J[3:]  # v_point = v_origin + w x r

    def joint_point_jacobian(self, joint_id: int, point_world: np.ndarray) -> np.ndarray:
        """(3, nv) Jacobian of a point fixed to the body of Pinocchio joint `joint_id`."""
        Jj = pin.getJointJacobian(self.model, self.data, joint_id, _LWA)
        r = np.asarray(point_world, dtype=float) - self.data.oMi[joint_id].translation
        return Jj[:3] - skew(r) @ Jj[3:]

    # -- one configuration, one call ---------------------------------------------------

    def frame_pose(self, q: np.ndarray, frame: str | int) -> np.ndarray:
        """Homogeneous transform T_world_frame (4, 4) at `q` (a copy)."""
        fid = self.frame(frame)
        self.update(q)
        return self.data.oMf[fid].homogeneous.copy()

    def frame_placement(self, q: np.ndarray, frame: str | int) -> pin.SE3:
        """T_world_frame at `q` as a Pinocchio SE3 (a copy)."""
        fid = self.frame(frame)
        self.update(q)
        return pin.SE3(self.data.oMf[fid])

    def frame_jacobian(
        self, q: np.ndarray, frame: str | int, reference: Reference = "local_world_aligned"
    ) -> np.ndarray:
        """Frame Jacobian (6, dof), rows [v; w], in the given reference frame, at `q`.

        `local_world_aligned`: velocity of the frame origin and angular velocity, both
        in world axes (the geometric Jacobian, Siciliano et al. 2009, Sec. 3.1).
        `local`: both in the frame's own axes. `world`: Pinocchio's spatial velocity at
        the world origin.
        """
        ref = reference_frame(reference)
        fid = self.frame(frame)
        self.update(q)
        return self.jacobian(fid, ref).copy()


__all__ = ["REFERENCES", "Kinematics", "Reference", "reference_frame"]
