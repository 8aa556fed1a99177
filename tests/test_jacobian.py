"""The geometric Jacobian from the joint axes against Pinocchio's and central differences of FK."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from planner.errors import InvalidValue
from planner.kinematics.jacobian import (
    condition_number,
    finite_difference_jacobian,
    geometric_jacobian,
    isotropy,
    manipulability,
    min_singular_value,
    sub_manipulator_manipulability,
    yoshikawa,
)
from planner.kinematics.kinematics import Kinematics
from planner.model.dh import DhRow, DhTable, robot_from_dh
from planner.model.robot import Robot

PR2_TORSO_ARM = ["torso_lift_joint"] + [
    f"r_{j}_joint"
    for j in (
        "shoulder_pan",
        "shoulder_lift",
        "upper_arm_roll",
        "elbow_flex",
        "forearm_roll",
        "wrist_flex",
        "wrist_roll",
    )
]


def stanford_arm() -> Robot:
    """Spong's Stanford arm (standard DH): RRP + spherical wrist, a prismatic joint inside."""
    P = np.pi / 2
    rows = (
        DhRow(d=0.4, alpha=-P),
        DhRow(d=0.15, alpha=P),
        DhRow(kind="prismatic", d=0.3, lower=0.0, upper=0.5),
        DhRow(alpha=-P),
        DhRow(alpha=P),
        DhRow(d=0.1),
    )
    return robot_from_dh(DhTable(rows, "standard"), "stanford")


@pytest.fixture(scope="module")
def robots(panda):
    return {
        "panda": (panda, "panda_link8"),
        "tiago": (Robot.from_name("tiago"), "arm_7_link"),  # prismatic torso + 7-DoF arm
        "pr2": (
            Robot.from_name("pr2", joints=PR2_TORSO_ARM),
            "r_wrist_roll_link",
        ),  # continuous joints
        "stanford_dh": (stanford_arm(), "tool"),
    }


@pytest.mark.parametrize("name", ["panda", "tiago", "pr2", "stanford_dh"])
@pytest.mark.parametrize("reference", ["local_world_aligned", "local", "world"])
def test_geometric_jacobian_matches_pinocchio_and_finite_differences(robots, name, reference):
    robot, frame = robots[name]
    rng = np.random.default_rng(7)
    for _ in range(4):
        q = robot.space.random_configuration(rng)
        J_axes = geometric_jacobian(Kinematics(robot), q, frame, reference)
        J_pin = Kinematics(robot).frame_jacobian(q, frame, reference)
        J_fd = finite_difference_jacobian(Kinematics(robot), q, frame, reference)
        assert J_axes.shape == (6, robot.dof)
        np.testing.assert_allclose(J_axes, J_pin, atol=1e-12)
        np.testing.assert_allclose(J_axes, J_fd, atol=1e-7)


def test_prismatic_column_is_pure_translation(robots):
    robot, frame = robots["tiago"]
    q = robot.space.random_configuration(np.random.default_rng(1))
    J = geometric_jacobian(Kinematics(robot), q, frame)
    torso = robot.joint_names.index("torso_lift_joint")
    np.testing.assert_allclose(J[3:, torso], 0.0)
    assert np.linalg.norm(J[:3, torso]) == pytest.approx(1.0)


def test_joints_that_do_not_move_a_frame_give_zero_columns(robots):
    robot, _ = robots["panda"]
    J = geometric_jacobian(Kinematics(robot), robot.space.neutral(), "panda_link3")
    np.testing.assert_allclose(J[:, 3:], 0.0)
    assert np.abs(J[:, :3]).max() > 0.1


def test_point_jacobian_matches_finite_differences(robots):
    robot, _ = robots["panda"]
    rng = np.random.default_rng(3)
    q = robot.space.random_configuration(rng)
    joint = robot.model.getJointId("panda_joint5")
    offset = np.array([0.03, -0.05, 0.1])  # a point fixed in the joint's body
    T = robot.model.createData()

    def point(qq):
        pin.forwardKinematics(robot.model, T, qq)
        return T.oMi[joint].act(offset)

    kin = Kinematics(robot)
    kin.update(q)
    J = kin.joint_point_jacobian(joint, point(q))
    h = 1e-6
    J_fd = np.column_stack(  # perturbed on the manifold: right for continuous joints too
        [
            (
                point(pin.integrate(robot.model, q, h * e))
                - point(pin.integrate(robot.model, q, -h * e))
            )
            / (2 * h)
            for e in np.eye(robot.dof)
        ]
    )
    np.testing.assert_allclose(J, J_fd, atol=1e-8)


def test_manipulability_of_the_planar_2r_arm_is_l1_l2_sin_theta2():
    # det J = l1 l2 sin(theta2) for the planar 2R arm (Siciliano et al. 2009, Sec. 3.3)
    l1, l2 = 0.7, 0.4
    robot = robot_from_dh(DhTable((DhRow(a=l1), DhRow(a=l2)), "standard"), "planar2r")
    for theta2 in (0.3, 1.2, -2.0):
        J = Kinematics(robot).frame_jacobian(np.array([0.4, theta2]), "tool")[:2]  # x, y rows
        assert yoshikawa(J) == pytest.approx(abs(l1 * l2 * np.sin(theta2)), rel=1e-12)
        assert sub_manipulator_manipulability(J) == pytest.approx(yoshikawa(J), rel=1e-12)
    J = Kinematics(robot).frame_jacobian(np.array([0.4, 0.0]), "tool")[:2]  # stretched: singular
    assert yoshikawa(J) == pytest.approx(0.0, abs=1e-12)
    assert condition_number(J) > 1e12
    assert isotropy(J) == pytest.approx(0.0, abs=1e-12)


def test_manipulability_indices_agree_with_their_definitions(robots):
    robot, frame = robots["panda"]
    J = Kinematics(robot).frame_jacobian(
        robot.space.random_configuration(np.random.default_rng(5)), frame
    )
    s = np.linalg.svd(J, compute_uv=False)
    m = manipulability(J)
    assert m.yoshikawa == pytest.approx(np.sqrt(np.linalg.det(J @ J.T)), rel=1e-9)
    assert m.condition_number == pytest.approx(s[0] / s[-1])
    assert m.isotropy == pytest.approx(s[-1] / s[0])
    assert m.min_singular_value == pytest.approx(min_singular_value(J)) == pytest.approx(s[-1])
    subs = [abs(np.linalg.det(np.delete(J, i, axis=1))) for i in range(7)]
    assert sub_manipulator_manipulability(J) == pytest.approx(sum(subs), rel=1e-12)


def test_bad_inputs_raise(robots):
    robot, frame = robots["panda"]
    with pytest.raises(InvalidValue):
        geometric_jacobian(Kinematics(robot), robot.space.neutral(), frame, "body")
    with pytest.raises(InvalidValue):
        finite_difference_jacobian(Kinematics(robot), robot.space.neutral(), frame, "body")
    with pytest.raises(InvalidValue):
        yoshikawa(np.zeros((7, 6)))  # tall: not a manipulator Jacobian


def test_kinematics_modules_export_what_they_define():
    import importlib

    for name in (
        "kinematics.jacobian",
        "model.dh",
        "kinematics.ik",
        "kinematics.nullspace",
        "kinematics.families",
        "collision.distance",
    ):
        module = importlib.import_module(f"planner.{name}")
        for symbol in module.__all__:
            assert getattr(module, symbol) is not None, (name, symbol)
