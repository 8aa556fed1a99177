"""Robot model loading, planning groups, locked joints, joint kinds, frames and geometry."""

from __future__ import annotations

import os
import shutil

import numpy as np
import pytest

from planner.errors import (
    FrameNotFound,
    GroupNotFound,
    JointNotFound,
    MeshNotFound,
    RobotNotFound,
    SceneFileError,
)
from planner.kinematics.kinematics import Kinematics
from planner.model.erd import erd_robot_names
from planner.model.robot import Robot
from tests.conftest import MBM, needs_mbm


@needs_mbm
def test_mbm_panda_group_from_srdf_chain():
    r = Robot(os.path.join(MBM, "panda.urdf"), os.path.join(MBM, "panda.srdf"), group="panda_arm")
    assert r.joint_names == [f"panda_joint{i}" for i in range(1, 8)]
    assert r.tip_frame == "panda_link8"
    assert r.collision_model.ngeoms == 11  # package://meshes/... resolved beside the URDF
    assert len(r.srdf.disabled_collisions) == 34  # 37 entries, 3 of them repeated


def test_robots_by_name_have_seven_or_more_joints():
    assert {"panda", "xarm7", "kinova"} <= set(erd_robot_names())
    for name in ("panda", "xarm7"):
        r = Robot.from_name(name)
        assert r.dof == 7
        assert all(j.kind == "revolute" for j in r.joints)


def test_unknown_robot_lists_known_names():
    with pytest.raises(RobotNotFound, match="panda"):
        Robot.from_name("pandaa")


def test_prismatic_and_continuous_joints_in_one_group():
    r = Robot.from_name("pr2", group="right_arm_and_torso")
    kinds = [j.kind for j in r.joints]
    assert kinds[0] == "prismatic" and kinds.count("continuous") == 2
    i = kinds.index("continuous")
    assert r.joints[i].lower == -np.inf and r.joints[i].upper == np.inf
    assert r.model.nq == r.dof + 2  # Pinocchio holds a continuous joint as (cos, sin)


def test_group_from_joint_list_locks_the_rest():
    r = Robot.from_name("tiago")
    assert r.joint_names[0] == "torso_lift_joint" and r.dof == 8
    assert "head_1_joint" in r.locked


def test_locked_values_move_the_locked_links():
    open_ = Robot.from_name(
        "panda", locked={"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04}
    )
    closed = Robot.from_name(
        "panda", locked={"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    )
    q = open_.space.neutral()
    a = Kinematics(open_).frame_pose(q, "panda_leftfinger")[:3, 3]
    b = Kinematics(closed).frame_pose(q, "panda_leftfinger")[:3, 3]
    assert np.linalg.norm(a - b) == pytest.approx(0.04, abs=1e-9)


def test_bad_names_are_clear_errors(panda):
    with pytest.raises(GroupNotFound, match="arm"):
        Robot.from_name("panda", group="arms")
    with pytest.raises(JointNotFound, match="panda_joint1"):
        Robot.from_name("panda", joints=["panda_joint1", "elbow"])
    with pytest.raises(FrameNotFound, match="panda_hand"):
        panda.frame_id("hand")


@needs_mbm
def test_missing_mesh_names_file_and_link(tmp_path):
    shutil.copy(os.path.join(MBM, "panda.urdf"), tmp_path / "panda.urdf")
    with pytest.raises(MeshNotFound, match="link0.obj.*panda_link0"):
        Robot(tmp_path / "panda.urdf")


def test_malformed_urdf(tmp_path):
    (tmp_path / "bad.urdf").write_text("<robot name='x'><link name='a'>")
    with pytest.raises(SceneFileError, match="not valid XML"):
        Robot(tmp_path / "bad.urdf")
    with pytest.raises(SceneFileError, match="not found"):
        Robot(tmp_path / "missing.urdf")


def test_frame_jacobian_matches_finite_differences(panda, rng):
    q = panda.space.random_configuration(rng)
    J = Kinematics(panda).frame_jacobian(q, "panda_hand", "local_world_aligned")
    eps = 1e-6
    for i in range(panda.dof):
        dq = np.zeros(panda.dof)
        dq[i] = eps
        p1 = Kinematics(panda).frame_pose(q + dq, "panda_hand")[:3, 3]
        p0 = Kinematics(panda).frame_pose(q - dq, "panda_hand")[:3, 3]
        assert np.allclose((p1 - p0) / (2 * eps), J[:3, i], atol=1e-6)
