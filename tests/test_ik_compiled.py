"""The compiled chain FK, Jacobian and IK loop, against Pinocchio and finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from planner.errors import InvalidValue
from planner.kinematics import ik_kernel
from planner.kinematics.chain import Chain, pose, pose_jacobian
from planner.kinematics.ik import IkSettings, IkSolver
from planner.kinematics.kinematics import Kinematics
from planner.model.robot import Robot

ARMS = [("panda", "panda_link8"), ("pr2", None), ("baxter", "right_gripper"), ("xarm7", None)]


@pytest.fixture(scope="module", params=ARMS, ids=[a for a, _ in ARMS])
def arm(request):
    name, frame = request.param
    robot = Robot.from_name(name)
    return robot, frame or robot.tip_frame


def _fresh_fk(robot: Robot, q: np.ndarray, frame: str) -> pin.SE3:
    """Pinocchio's FK on a new Data: independent of the solver's own FK."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, robot.space.q_pin(q))
    return pin.updateFramePlacement(robot.model, data, robot.frame_id(frame))


def test_chain_pose_and_jacobian_match_pinocchio(arm):
    robot, frame = arm
    chain = Chain.of(robot, frame)
    kin = Kinematics(robot)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = robot.space.random_configuration(rng)
        T, J = pose_jacobian(chain, q)
        np.testing.assert_allclose(T, _fresh_fk(robot, q, frame).homogeneous, atol=1e-12)
        np.testing.assert_allclose(J, kin.frame_jacobian(q, frame), atol=1e-12)
        np.testing.assert_allclose(pose(chain, q), T, atol=0)


def test_chain_jacobian_matches_finite_differences(arm):
    robot, frame = arm
    chain = Chain.of(robot, frame)
    rng = np.random.default_rng(1)
    h = 1e-6
    for _ in range(10):
        q = robot.space.random_configuration(rng)
        T, J = pose_jacobian(chain, q)
        fd = np.empty_like(J)
        for i in range(robot.dof):
            dq = np.zeros(robot.dof)
            dq[i] = h
            Tp, Tm = pose(chain, q + dq), pose(chain, q - dq)
            fd[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            # world angular velocity: log3(R(q + h) R(q - h)^T) / 2h
            fd[3:, i] = pin.log3(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * h)
        np.testing.assert_allclose(J, fd, atol=1e-7)


def test_pose_error_is_the_rotation_log_everywhere_including_near_pi():
    rng = np.random.default_rng(2)
    e = np.empty(6)
    angles = [0.0, 1e-9, 1e-4, 0.5, 2.0, 3.0, np.pi - 1e-3, np.pi - 1e-7, np.pi]
    for theta in angles:
        for _ in range(5):
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            R = pin.exp3(rng.normal(size=3))
            Rt = pin.exp3(theta * axis) @ R
            p, pt = rng.normal(size=3), rng.normal(size=3)
            ik_kernel.pose_error(R, p, Rt, pt, e, 6)
            np.testing.assert_allclose(e[:3], pt - p, atol=1e-15)
            w = e[3:]
            # the angle is exact; the axis up to the sign at exactly pi
            assert abs(np.linalg.norm(w) - theta) < 1e-9
            np.testing.assert_allclose(pin.exp3(w), Rt @ R.T, atol=1e-9)
            if theta < np.pi - 1e-6:
                np.testing.assert_allclose(w, pin.log3(Rt @ R.T), atol=1e-8)


@pytest.mark.parametrize("method", ["dls", "pinv", "wpinv"])
def test_compiled_ik_solves_targets_checked_by_a_fresh_fk(arm, method):
    robot, frame = arm
    tol = 1e-5
    # bounded by iterations, not time: the same result on any machine
    s = IkSettings(method=method, tolerance=tol, time_budget=60.0, iteration_budget=3000)
    solver = IkSolver(robot, frame, s)
    kin = Kinematics(robot)
    rng = np.random.default_rng(3)
    solved = 0
    for _ in range(25):
        T = kin.frame_placement(robot.space.random_configuration(rng), frame)
        res = solver.solve(T)
        if not res.solved:
            continue
        solved += 1
        M = _fresh_fk(robot, res.q, frame)
        dp = np.linalg.norm(M.translation - T.translation)
        dtheta = np.linalg.norm(pin.log3(M.rotation.T @ T.rotation))
        assert np.hypot(dp, dtheta) <= tol
        assert abs(dp - res.position_error) < 1e-9 and abs(dtheta - res.rotation_error) < 1e-9
        assert robot.space.within_limits(res.q, tol=0.0)
        assert np.all(np.abs(res.q[robot.space.continuous]) <= np.pi)  # continuous joints wrapped
    assert solved >= 24


def test_compiled_ik_is_deterministic_given_its_seed(panda):
    kin = Kinematics(panda)
    rng = np.random.default_rng(5)
    targets = [
        kin.frame_placement(panda.space.random_configuration(rng), "panda_link8") for _ in range(8)
    ]
    s = IkSettings(time_budget=60.0, iteration_budget=400, seed=7, max_iterations=5)
    a = IkSolver(panda, "panda_link8", s).solve_many(targets)
    b = IkSolver(panda, "panda_link8", s).solve_many(targets)
    assert [r.iterations for r in a] == [r.iterations for r in b]
    assert sum(r.restarts for r in a) > 0
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.q, y.q)


def test_position_only_and_array_batches(panda):
    kin = Kinematics(panda)
    rng = np.random.default_rng(6)
    points = np.array(
        [
            kin.frame_pose(panda.space.random_configuration(rng), "panda_hand")[:3, 3]
            for _ in range(10)
        ]
    )
    s = IkSettings(position_only=True, time_budget=60.0, iteration_budget=2000)
    results = IkSolver(panda, "panda_hand", s).solve_many(points)
    assert len(results) == 10 and all(r.solved for r in results)
    for p, r in zip(points, results, strict=True):
        assert np.linalg.norm(_fresh_fk(panda, r.q, "panda_hand").translation - p) <= 1e-5
        assert r.rotation_error == 0.0


def test_a_seed_outside_the_limits_is_clamped_and_a_bad_seed_is_named(panda):
    kin = Kinematics(panda)
    q = panda.space.random_configuration(np.random.default_rng(8))
    T = kin.frame_placement(q, "panda_link8")
    solver = IkSolver(panda, "panda_link8", IkSettings(time_budget=60.0, iteration_budget=3000))
    res = solver.solve(T, panda.space.upper + 1.0)
    assert res.solved and panda.space.within_limits(res.q, tol=0.0)
    with pytest.raises(InvalidValue, match="IK seed"):
        solver.solve(T, np.full(7, np.nan))
    with pytest.raises(InvalidValue, match="IK seed"):
        solver.solve(T, np.zeros(3))
