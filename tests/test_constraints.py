"""Task-space constraints: every Jacobian against finite differences; regions, stacks, specs."""

from __future__ import annotations

import numpy as np
import pytest

from planner.constraints import (
    AxisConstraint,
    BallRegion,
    BoxRegion,
    Constraint,
    Equality,
    FunctionConstraint,
    LineConstraint,
    OrientationConstraint,
    PlaneConstraint,
    PointConstraint,
    RelativePoseConstraint,
    StackedConstraint,
    TsrConstraint,
)
from planner.errors import FrameNotFound, InvalidValue, MissingKey, UnknownKey
from planner.io.constraint_spec import constraints_from_spec
from planner.io.moveit.constraints import constraints_from_moveit
from planner.kinematics.kinematics import Kinematics
from planner.planning.manifold import Manifold, ProjectionSettings, Projector

TCP = "panda_hand_tcp"
Q_REF = np.array([0.3, -0.4, 0.2, -2.1, 0.1, 1.9, 0.6])


def _pose(robot, q, frame=TCP):
    return Kinematics(robot).frame_pose(q, frame)


def _rotz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _factories():
    """(id, builder(robot) -> Constraint): every constraint class, with its variants."""

    def orientation_lock(r):
        return OrientationConstraint(r, TCP, _pose(r, Q_REF)[:3, :3])

    def orientation_euler(r):
        R = _pose(r, Q_REF)[:3, :3] @ _rotz(0.2)
        return OrientationConstraint(
            r, TCP, R, axis_tolerances=(0.1, 0.1, np.pi), parameterization="xyz_euler"
        )

    def axis_cone(r):
        return AxisConstraint(r, TCP, [0, 0, 1], [0, 0, -1], angle=np.deg2rad(2))

    def axis_exact(r):
        return AxisConstraint(r, "panda_link6", [1, 0, 0], [0.3, 0.2, 0.9])

    def plane(r):
        return PlaneConstraint(
            r, TCP, [0.5, 0, 0.2], [0.1, 0, 1], offset=[0, 0, 0.02], bounds=(0, 0.05)
        )

    def line(r):
        return LineConstraint(r, TCP, [0.4, 0.1, 0.3], [1, 1, 0], offset=[0.01, 0, 0], radius=0.02)

    def point_fixed(r):
        return PointConstraint(r, "panda_link7", _pose(r, Q_REF, "panda_link7")[:3, 3])

    def point_box(r):
        return PointConstraint(
            r,
            TCP,
            [0.5, 0, 0.3],
            lower=[-0.1, -0.2, 0],
            upper=[0.1, 0.2, 0.05],
            R_world_region=_rotz(0.5),
        )

    def tsr(r):
        T0_w = _pose(r, Q_REF)
        Tw_e = np.eye(4)
        Tw_e[:3, 3] = [0, 0, 0.05]
        Bw = [[-0.05, 0.05], [-0.05, 0.05], [0, 0], [-0.1, 0.1], [-0.1, 0.1], [-np.pi, np.pi]]
        return TsrConstraint(r, TCP, T0_w, Tw_e, Bw)

    def relative(r):
        return RelativePoseConstraint.at(r, Q_REF, "panda_link4", TCP)

    def function(r):
        return FunctionConstraint(
            r,
            lambda q: np.array([np.sin(q[0]) * q[3], q[1] ** 2]),
            lambda q: np.array(
                [[np.cos(q[0]) * q[3], 0, 0, np.sin(q[0]), 0, 0, 0], [0, 2 * q[1], 0, 0, 0, 0, 0]]
            ),
            2,
        )

    def stacked(r):
        return StackedConstraint([axis_cone(r), plane(r), point_box(r)])

    return [
        ("orientation_lock", orientation_lock),
        ("orientation_euler_free_z", orientation_euler),
        ("axis_cone", axis_cone),
        ("axis_exact", axis_exact),
        ("plane_slab", plane),
        ("line_tube", line),
        ("point_fixed", point_fixed),
        ("point_box", point_box),
        ("tsr", tsr),
        ("relative_pose", relative),
        ("function", function),
        ("stacked", stacked),
    ]


FACTORIES = _factories()


def finite_difference_jacobian(c: Constraint, q: np.ndarray, step: float = 1e-6) -> np.ndarray:
    """Central differences of `compute_error`: the independent truth for every constraint."""
    J = np.zeros((c.dim, len(q)))
    for i in range(len(q)):
        dq = np.zeros(len(q))
        dq[i] = step
        J[:, i] = (c.compute_error(q + dq) - c.compute_error(q - dq)) / (2 * step)
    return J


@pytest.mark.parametrize("name,build", FACTORIES, ids=[n for n, _ in FACTORIES])
def test_every_jacobian_matches_finite_differences(panda, name, build):
    c = build(panda)
    rng = np.random.default_rng(7)
    for _ in range(6):
        q = np.clip(Q_REF + rng.normal(0, 0.35, panda.dof), panda.space.lower, panda.space.upper)
        J = c.compute_jacobian(q)
        assert J.shape == (c.dim, panda.dof)
        J_fd = finite_difference_jacobian(c, q)
        np.testing.assert_allclose(J, J_fd, atol=2e-6 * max(1.0, np.abs(J_fd).max()), err_msg=name)
        assert c.compute_error(q).shape == (c.dim,)


def test_a_broken_analytic_jacobian_is_caught_by_the_checker(panda):
    wrong = FunctionConstraint(
        panda, lambda q: np.array([q[0] * q[1]]), lambda q: np.array([[q[1], 0, 0, 0, 0, 0, 0]]), 1
    )
    J_fd = finite_difference_jacobian(wrong, Q_REF)
    assert np.abs(wrong.compute_jacobian(Q_REF) - J_fd).max() > 0.1


def test_axis_error_norm_is_the_angle_and_the_cone_residual_is_the_excess(panda):
    c = AxisConstraint(panda, TCP, [0, 0, 1], [0, 0, -1], angle=np.deg2rad(2))
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = panda.space.random_configuration(rng)
        theta = c.axis_angle(q)
        assert np.linalg.norm(c.compute_error(q)) == pytest.approx(theta, abs=1e-9)
        assert c.residual(q) == pytest.approx(max(0.0, theta - np.deg2rad(2)), abs=1e-9)


def test_regions_distance_is_zero_inside_and_euclidean_outside():
    box = BoxRegion([-1, 0], [1, 0])
    assert box.distance(np.array([0.5, 0.0])) == 0.0
    assert box.distance(np.array([2.0, 0.5])) == pytest.approx(np.hypot(1.0, 0.5))
    assert box.free_rows.tolist() == [True, False]
    ball = BallRegion(2, 0.1)
    assert ball.distance(np.array([0.06, 0.08])) == 0.0
    assert ball.distance(np.array([0.3, 0.4])) == pytest.approx(0.4)
    assert Equality(3).distance(np.array([0.0, 3.0, 4.0])) == pytest.approx(5.0)
    with pytest.raises(InvalidValue):
        BoxRegion([1.0], [0.0])
    with pytest.raises(InvalidValue):
        BallRegion(2, 0.0)


def test_projection_leaves_states_inside_an_inequality_where_they_are(panda):
    c = AxisConstraint(panda, TCP, [0, 0, 1], [0, 0, -1], angle=np.deg2rad(20))
    M = Manifold(panda, c)
    P = Projector(M, ProjectionSettings(tolerance=1e-6))
    q_down = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])  # tool axis about 6 deg from down
    assert 0.0 < c.axis_angle(q_down) < np.deg2rad(20)
    x = M.lift(q_down)
    assert P.newton(x)
    np.testing.assert_array_equal(x[: panda.dof], q_down)  # inside: not moved at all
    # outside the cone: moved onto its boundary (not to its centre)
    q_tilted = q_down + np.array([0, 0, 0, 0, 0.0, 0.45, 0])
    assert c.axis_angle(q_tilted) > np.deg2rad(20)
    x = M.lift(q_tilted)
    assert P.newton(x)
    assert c.axis_angle(x[: panda.dof]) == pytest.approx(np.deg2rad(20), abs=1e-5)
    assert M.in_regions(x)


def test_stack_keeps_each_member_region_and_tolerance_and_shares_one_fk(panda):
    a = AxisConstraint(panda, TCP, [0, 0, 1], [0, 0, -1], angle=0.05, tolerance=1e-3)
    p = PlaneConstraint(panda, TCP, [0, 0, 0.3], [0, 0, 1], tolerance=2e-3)
    s = StackedConstraint([a, StackedConstraint([p])])
    assert s.members == [a, p] and s.dim == 3
    assert s.tolerances.tolist() == [1e-3, 2e-3]
    q = Q_REF
    np.testing.assert_allclose(
        s.compute_error(q), np.concatenate([a.error(s.kinematics), p.error(s.kinematics)])
    )
    assert a.kinematics is p.kinematics is s.kinematics
    np.testing.assert_allclose(s.residuals(q), [a.residual(q), p.residual(q)])
    with pytest.raises(InvalidValue):
        StackedConstraint([])


def test_function_constraint_checks_the_shapes_it_is_given(panda):
    bad = FunctionConstraint(panda, lambda q: np.zeros(3), lambda q: np.zeros((2, 7)), 2)
    with pytest.raises(InvalidValue, match="shape"):
        bad.compute_error(Q_REF)
    with pytest.raises(InvalidValue):
        FunctionConstraint(panda, 3, lambda q: q, 1)


def test_constructors_validate_their_input(panda):
    with pytest.raises(FrameNotFound):
        AxisConstraint(panda, "no_such_link", [0, 0, 1], [0, 0, 1])
    with pytest.raises(InvalidValue):
        AxisConstraint(panda, TCP, [0, 0, 0], [0, 0, 1])
    with pytest.raises(InvalidValue):
        AxisConstraint(panda, TCP, [0, 0, 1], [0, 0, 1], angle=2.0)
    with pytest.raises(InvalidValue):
        OrientationConstraint(panda, TCP, np.ones((3, 3)))
    with pytest.raises(InvalidValue):
        TsrConstraint(panda, TCP, np.eye(4), np.eye(4), np.zeros((5, 2)))
    with pytest.raises(InvalidValue):
        PointConstraint(panda, TCP, [0, 0, 0], radius=0.1, lower=[0, 0, 0], upper=[1, 1, 1])
    with pytest.raises(InvalidValue):
        Constraint.__init__(PlaneConstraint.__new__(PlaneConstraint), panda, tolerance=-1.0)


def test_scene_spec_builds_constraints_and_settings(panda):
    spec = {
        "space": "Atlas",
        "projection": "plain",
        "items": [
            {
                "type": "axis",
                "frame": TCP,
                "axis": [0, 0, 1],
                "direction": [0, 0, -1],
                "angle_deg": 2,
            },
            {
                "type": "plane",
                "frame": TCP,
                "point": [0, 0, 0.1],
                "normal": [0, 0, 1],
                "tolerance": 0.002,
            },
            {
                "type": "orientation",
                "frame": TCP,
                "target": {"rpy": [3.14159, 0, 0]},
                "axis_tolerances_deg": [5, 5, 180],
            },
            {
                "type": "tsr",
                "frame": TCP,
                "T0_w": {"xyz": [0.5, 0, 0.2]},
                "bounds": [[-0.1, 0.1]] * 3 + [[0, 0]] * 3,
            },
            {"type": "line", "frame": TCP, "point": [0.5, 0, 0.2], "direction": [1, 0, 0]},
            {"type": "point", "frame": TCP, "target": [0.5, 0, 0.2], "radius": 0.05},
            {
                "type": "relative_pose",
                "frame_a": "panda_link4",
                "frame_b": TCP,
                "pose": {"xyz": [0.3, 0, 0]},
            },
        ],
    }
    spec_read = constraints_from_spec(panda, spec)
    cs = spec_read.constraints
    assert [type(c).__name__ for c in cs] == [
        "AxisConstraint",
        "PlaneConstraint",
        "OrientationConstraint",
        "TsrConstraint",
        "LineConstraint",
        "PointConstraint",
        "RelativePoseConstraint",
    ]
    assert spec_read.settings.space == "Atlas" and spec_read.settings.projection == "plain"
    assert cs[0].angle == pytest.approx(np.deg2rad(2))
    assert cs[1].tolerance == 0.002
    assert cs[2].dim == 2  # the free z axis is dropped
    assert constraints_from_spec(panda, spec["items"][:1]).settings is None
    with pytest.raises(UnknownKey, match="angle_deg"):
        constraints_from_spec(
            panda,
            [
                {
                    "type": "axis",
                    "frame": TCP,
                    "axis": [0, 0, 1],
                    "direction": [0, 0, 1],
                    "angel_deg": 2,
                }
            ],
        )
    with pytest.raises(InvalidValue, match="one of"):
        constraints_from_spec(panda, [{"type": "cone"}])
    with pytest.raises(MissingKey):
        constraints_from_spec(panda, [{"type": "plane", "frame": TCP, "point": [0, 0, 0]}])
    with pytest.raises(UnknownKey, match="space"):
        constraints_from_spec(panda, {"spaces": "Atlas", "items": spec["items"][:1]})
    with pytest.raises(InvalidValue, match="Projected"):
        constraints_from_spec(panda, {"space": "Tangent", "items": spec["items"][:1]})


def test_moveit_path_constraints_become_constraints(panda):
    T = _pose(panda, Q_REF)

    pc = {
        "orientation_constraints": [
            {
                "header": {"frame_id": "panda_link0"},
                "link_name": TCP,
                "orientation": {"x": 1.0, "y": 0.0, "z": 0.0, "w": 0.0},
                "absolute_x_axis_tolerance": 0.1,
                "absolute_y_axis_tolerance": 0.1,
                "absolute_z_axis_tolerance": 3.14159,
            }
        ],
        "position_constraints": [
            {
                "header": {"frame_id": "panda_link0"},
                "link_name": TCP,
                "target_point_offset": {"x": 0, "y": 0, "z": 0.01},
                "constraint_region": {
                    "primitives": [{"type": 1, "dimensions": [0.4, 0.6, 0.2]}],
                    "primitive_poses": [
                        {
                            "position": {"x": T[0, 3], "y": T[1, 3], "z": T[2, 3]},
                            "orientation": {"w": 1},
                        }
                    ],
                },
            },
            {
                "link_name": TCP,
                "constraint_region": {
                    "primitives": [{"type": 3, "dimensions": [0.3, 0.1]}],
                    "primitive_poses": [{"position": [0.5, 0, 0.3], "orientation": [0, 0, 0, 1]}],
                },
            },
        ],
        "joint_constraints": [
            {
                "joint_name": "panda_joint1",
                "position": 0.3,
                "tolerance_above": 0.2,
                "tolerance_below": 0.1,
            }
        ],
    }
    cs = constraints_from_moveit(panda, pc)
    kinds = [type(c).__name__ for c in cs]
    assert kinds == [
        "OrientationConstraint",
        "PointConstraint",
        "LineConstraint",
        "PlaneConstraint",
        "FunctionConstraint",
    ]
    o = cs[0]
    assert o.parameterization == "xyz_euler" and o.dim == 2
    assert cs[1].residual(Q_REF) == 0.0  # the TCP (+ 1 cm) is inside the box around it
    j = cs[4]
    assert j.residual(Q_REF) == 0.0
    assert j.residual(Q_REF + np.array([0.4, 0, 0, 0, 0, 0, 0])) == pytest.approx(0.2)
    with pytest.raises(InvalidValue, match="fixed frame"):
        constraints_from_moveit(
            panda,
            {
                "orientation_constraints": [
                    dict(pc["orientation_constraints"][0], header={"frame_id": "panda_link3"})
                ]
            },
        )
    with pytest.raises(UnknownKey):
        constraints_from_moveit(panda, {"orientation_constraint": []})


@pytest.mark.parametrize("name,build", FACTORIES, ids=[n for n, _ in FACTORIES])
def test_batch_residuals_match_one_by_one(panda, name, build):
    c = build(panda)
    rng = np.random.default_rng(11)
    Q = np.array(
        [
            np.clip(Q_REF + rng.normal(0, 0.5, 7), panda.space.lower, panda.space.upper)
            for _ in range(8)
        ]
    )
    np.testing.assert_allclose(c.residuals_along(Q), [c.residuals(q) for q in Q], atol=1e-12)


def test_two_arms_holding_one_object_relative_pose():
    from planner.model.robot import Robot

    joints = [
        f"{s}_{j}" for s in ("left", "right") for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
    ]
    baxter = Robot.from_name("baxter", joints=joints)
    rng = np.random.default_rng(5)
    q0 = baxter.space.random_configuration(rng)
    hold = RelativePoseConstraint.at(
        baxter, q0, "left_gripper_base_link", "right_gripper_base_link"
    )
    assert hold.residual(q0) < 1e-9
    for _ in range(4):
        q = np.clip(q0 + rng.normal(0, 0.3, baxter.dof), baxter.space.lower, baxter.space.upper)
        J_fd = finite_difference_jacobian(hold, q)
        np.testing.assert_allclose(
            hold.compute_jacobian(q), J_fd, atol=2e-6 * max(1.0, np.abs(J_fd).max())
        )
    # a disturbed configuration projects back onto "both grippers keep their relative pose"
    M = Manifold(baxter, hold)
    P = Projector(M, ProjectionSettings(tolerance=1e-8))
    x = M.lift(
        np.clip(q0 + rng.normal(0, 0.05, baxter.dof), baxter.space.lower, baxter.space.upper)
    )
    assert hold.residual(x) > 1e-3
    assert P.newton(x)
    Ta = Kinematics(baxter).frame_pose(x, "left_gripper_base_link")
    Tb = Kinematics(baxter).frame_pose(x, "right_gripper_base_link")
    np.testing.assert_allclose(np.linalg.inv(Ta) @ Tb, hold.T_target.homogeneous, atol=1e-7)
