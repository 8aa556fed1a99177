"""Null-space projection, prioritised task stacks and secondary objectives on the Panda."""

from __future__ import annotations

import numpy as np
import pytest

from planner.collision.distance import ClearanceQuery
from planner.errors import InvalidValue
from planner.kinematics.ik import IkSettings, IkSolver
from planner.kinematics.jacobian import yoshikawa
from planner.kinematics.kinematics import Kinematics
from planner.kinematics.linalg import pseudo_inverse
from planner.kinematics.nullspace import (
    ClearanceObjective,
    JointLimitObjective,
    ManipulabilityObjective,
    NullSpaceSettings,
    Task,
    WeightedSum,
    big_task_vector_step,
    combine,
    limit_margin,
    null_space_ascent,
    null_space_projector,
    recursive_null_space_step,
    task_priority_step,
)
from planner.model.spatial import pose_from_xyz_rpy
from planner.world.shapes import Sphere
from planner.world.world import Obstacle, World

FLANGE = "panda_link8"


@pytest.fixture(scope="module")
def config(panda):
    rng = np.random.default_rng(21)
    return panda.space.random_configuration(rng), rng


def test_null_space_motion_does_not_move_the_task(panda, config):
    q, rng = config
    J = Kinematics(panda).frame_jacobian(q, FLANGE)
    N = null_space_projector(J)
    h = rng.normal(size=7)
    assert np.linalg.norm(J @ N @ h) < 1e-12 * np.linalg.norm(h)
    np.testing.assert_allclose(N @ N, N, atol=1e-12)  # a projector
    np.testing.assert_allclose(N, N.T, atol=1e-12)  # orthogonal
    assert np.linalg.matrix_rank(N, tol=1e-9) == 1  # 7 joints, 6 task dimensions
    dx = rng.normal(size=6)
    np.testing.assert_allclose(J @ combine(J, dx, h, beta=0.7), dx, atol=1e-10)


def test_a_null_space_step_changes_the_pose_at_second_order_only(panda, config):
    q, rng = config
    J = Kinematics(panda).frame_jacobian(q, FLANGE)
    n = null_space_projector(J) @ rng.normal(size=7)
    n /= np.linalg.norm(n)
    p0 = Kinematics(panda).frame_pose(q, FLANGE)[:3, 3]
    drift = [
        np.linalg.norm(Kinematics(panda).frame_pose(q + a * n, FLANGE)[:3, 3] - p0)
        for a in (0.02, 0.01, 0.005)
    ]
    ratios = [drift[0] / drift[1], drift[1] / drift[2]]
    np.testing.assert_allclose(ratios, 4.0, rtol=0.05)  # halving the step quarters the drift
    h = rng.normal(size=7)
    h /= np.linalg.norm(h)  # an unprojected step of the same size moves the pose at first order
    assert (
        np.linalg.norm(Kinematics(panda).frame_pose(q + 0.005 * h, FLANGE)[:3, 3] - p0)
        > 20 * drift[2]
    )


def test_recursive_projection_is_the_nested_formula(panda, config):
    q, rng = config
    J_full = Kinematics(panda).frame_jacobian(q, FLANGE)
    tasks = [
        Task(J_full[:3], rng.normal(size=3)),
        Task(J_full[3:5], rng.normal(size=2)),
        Task(np.eye(7), rng.normal(size=7)),
    ]
    betas = [1.0, 0.5, 1.0]
    T = [pseudo_inverse(t.J) @ t.dx for t in tasks]
    N = [b * (np.eye(7) - pseudo_inverse(t.J) @ t.J) for t, b in zip(tasks, betas, strict=True)]
    expected = T[0] + N[0] @ (T[1] + N[1] @ T[2])
    dq = recursive_null_space_step(tasks, betas)
    np.testing.assert_allclose(dq, expected, atol=1e-12)
    np.testing.assert_allclose(tasks[0].J @ dq, tasks[0].dx, atol=1e-10)  # the first task is met


def test_task_priority_meets_every_compatible_task(panda, config):
    q, rng = config
    J = Kinematics(panda).frame_jacobian(q, FLANGE)
    position, orientation = Task(J[:3], rng.normal(size=3)), Task(J[3:], rng.normal(size=3))
    posture = Task(np.eye(7), rng.normal(size=7))
    dq = task_priority_step([position, orientation, posture])
    np.testing.assert_allclose(J[:3] @ dq, position.dx, atol=1e-9)
    np.testing.assert_allclose(J[3:] @ dq, orientation.dx, atol=1e-9)
    # the posture task gets the one remaining direction: its error is the least possible
    N = null_space_projector(J)
    best = dq + N @ (posture.dx - dq)
    assert np.linalg.norm(dq - posture.dx) <= np.linalg.norm(best - posture.dx) + 1e-9
    # a conflicting lower task never disturbs a higher one
    clash = Task(J[:3], -position.dx)
    np.testing.assert_allclose(
        J[:3] @ task_priority_step([position, clash]), position.dx, atol=1e-9
    )


def test_big_task_vector_is_the_weighted_least_squares_step(panda, config):
    q, rng = config
    J = Kinematics(panda).frame_jacobian(q, FLANGE)
    tasks = [
        Task(J[:3], rng.normal(size=3), precision=100.0),
        Task(np.eye(7), rng.normal(size=7), 0.1),
    ]
    W = np.diag(rng.uniform(0.01, 0.1, 7))
    dq = big_task_vector_step(tasks, W)
    # the weighted least-squares step: q+ = q + [sum J_i^T C_i J_i + W]^-1 [sum J_i^T C_i dx_i]
    A = W + sum(t.precision * t.J.T @ t.J for t in tasks)
    b = sum(t.precision * t.J.T @ t.dx for t in tasks)
    np.testing.assert_allclose(dq, np.linalg.solve(A, b), atol=1e-10)
    # Woodbury: (J^T C J + W)^-1 J^T C = W^-1 J^T (J W^-1 J^T + C^-1)^-1
    C = np.eye(3) * 100.0
    Ji = J[:3]
    lhs = np.linalg.solve(Ji.T @ C @ Ji + W, Ji.T @ C)
    Wi = np.linalg.inv(W)
    rhs = Wi @ Ji.T @ np.linalg.inv(Ji @ Wi @ Ji.T + np.linalg.inv(C))
    np.testing.assert_allclose(lhs, rhs, atol=1e-10)
    # a very precise task is met almost exactly
    strict = big_task_vector_step([Task(J[:3], tasks[0].dx, 1e10), tasks[1]], W)
    np.testing.assert_allclose(J[:3] @ strict, tasks[0].dx, atol=1e-6)


def test_liegeois_gradient_matches_finite_differences(panda, config):
    q, _ = config
    obj = JointLimitObjective(panda)
    h = 1e-6
    fd = np.array([(obj.value(q + h * e) - obj.value(q - h * e)) / (2 * h) for e in np.eye(7)])
    np.testing.assert_allclose(obj.gradient(q), fd, atol=1e-8)
    assert obj.value(panda.space.neutral()) == 0.0 and obj.value(q) < 0.0


def test_joint_limit_margin_increases_by_self_motion(panda):
    q = np.array(
        [panda.space.upper[0] - 0.05, 0.5, 0.3, -1.8, 0.4, 1.5, 0.2]
    )  # joint 1 near its limit
    T = Kinematics(panda).frame_placement(q, FLANGE)
    solver = IkSolver(panda, FLANGE, IkSettings(tolerance=1e-6))
    res = null_space_ascent(solver, T, q, JointLimitObjective(panda))
    assert res.value_after > res.value_before
    assert limit_margin(panda, res.q) > limit_margin(panda, q) + 0.05
    assert res.error <= 1e-6 and panda.space.within_limits(res.q)
    M = Kinematics(panda).frame_pose(res.q, FLANGE)
    np.testing.assert_allclose(M, T.homogeneous, atol=1e-5)


def test_manipulability_increases_by_self_motion(panda):
    q = np.array([0.3, 0.2, 0.5, -0.4, 0.2, 0.8, 0.1])  # nearly stretched: low manipulability
    T = Kinematics(panda).frame_placement(q, FLANGE)
    solver = IkSolver(panda, FLANGE)
    obj = ManipulabilityObjective(panda, FLANGE)
    res = null_space_ascent(solver, T, q, obj, NullSpaceSettings(steps=30))
    before = yoshikawa(Kinematics(panda).frame_jacobian(q, FLANGE))
    after = yoshikawa(Kinematics(panda).frame_jacobian(res.q, FLANGE))
    assert after > 1.05 * before and res.error <= 1e-5


@pytest.fixture(scope="module")
def near_ball(panda):
    q = np.array([0.0, 0.3, 0.0, -1.8, 0.0, 2.0, 0.8])
    p = Kinematics(panda).frame_pose(q, "panda_link4")[:3, 3]
    # a ball: the closest point of a convex hull to it is unique, so the distance is smooth
    ball = Obstacle("ball", Sphere(0.05), pose_from_xyz_rpy(p + [0.0, 0.2, 0.0], [0, 0, 0]))
    return q, World((ball,))


def test_clearance_gradient_matches_finite_differences(panda, near_ball):
    q, world = near_ball
    query = ClearanceQuery(panda, world)
    c = query.nearest(q)
    assert 0.0 < c.distance < 0.1 and c.obstacle == "ball"
    np.testing.assert_allclose(
        np.linalg.norm(c.point_robot - c.point_obstacle), c.distance, atol=1e-9
    )
    obj = ClearanceObjective(panda, query)
    g = obj.gradient(q)
    h = 1e-4  # GJK's tolerance makes smaller steps noisy
    rng = np.random.default_rng(2)
    for _ in range(3):
        d = rng.normal(size=7)
        d /= np.linalg.norm(d)
        fd = (query.nearest(q + h * d).distance - query.nearest(q - h * d).distance) / (2 * h)
        assert g @ d == pytest.approx(fd, abs=1e-4)


def test_obstacle_clearance_increases_by_self_motion(panda, near_ball):
    q, world = near_ball
    T = Kinematics(panda).frame_placement(q, FLANGE)
    query = ClearanceQuery(panda, world)
    solver = IkSolver(panda, FLANGE)
    res = null_space_ascent(solver, T, q, ClearanceObjective(panda, query))
    assert query.nearest(res.q).distance > query.nearest(q).distance + 0.02
    assert res.error <= 1e-5 and panda.space.within_limits(res.q)
    both = WeightedSum([(1.0, JointLimitObjective(panda)), (1.0, ClearanceObjective(panda, query))])
    res2 = null_space_ascent(solver, T, q, both)
    assert res2.value_after > res2.value_before


def test_bad_tasks_raise():
    with pytest.raises(InvalidValue):
        Task(np.eye(3), np.zeros(2))
    with pytest.raises(InvalidValue):
        Task(np.eye(3), np.zeros(3), precision=0.0)
    with pytest.raises(InvalidValue):
        recursive_null_space_step([])
    with pytest.raises(InvalidValue):
        task_priority_step([Task(np.eye(3), np.zeros(3)), Task(np.eye(4), np.zeros(4))])
    with pytest.raises(InvalidValue):
        recursive_null_space_step([Task(np.eye(3), np.zeros(3))], betas=[1.0, 2.0])
    with pytest.raises(InvalidValue):
        big_task_vector_step([Task(np.eye(3), np.zeros(3))], W=np.eye(2))
    with pytest.raises(InvalidValue):
        WeightedSum([])
