"""IK methods against their textbook formulas, and IK results checked by forward kinematics."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from planner.errors import IkMethodNotFound, InvalidValue
from planner.kinematics.ik import (
    METHODS,
    DampedLeastSquares,
    IkSettings,
    IkSolver,
    PseudoInverse,
    SelectivelyDampedLeastSquares,
    WeightedPseudoInverse,
    as_target,
    make_method,
    solve_ik,
)
from planner.kinematics.kinematics import Kinematics
from planner.model.dh import DhRow, DhTable, robot_from_dh
from planner.model.robot import Robot

FLANGE = "panda_link8"


def pose_error(robot: Robot, q: np.ndarray, frame: str, T: pin.SE3) -> tuple[float, float]:
    """Position [m] and rotation [rad] error of FK(q) against T, computed independently."""
    M = Kinematics(robot).frame_placement(q, frame)
    return float(np.linalg.norm(M.translation - T.translation)), float(
        np.linalg.norm(pin.log3(M.rotation.T @ T.rotation))
    )


def targets(robot: Robot, frame: str, n: int, seed: int) -> list[pin.SE3]:
    rng = np.random.default_rng(seed)
    return [
        Kinematics(robot).frame_placement(robot.space.random_configuration(rng), frame)
        for _ in range(n)
    ]


@pytest.fixture(scope="module")
def jacobian_and_error(panda):
    rng = np.random.default_rng(0)
    J = Kinematics(panda).frame_jacobian(panda.space.random_configuration(rng), FLANGE, "local")
    return J, rng.normal(size=6) * 0.05


# -- the methods' formulas ----------------------------------------------------------------


def test_pinv_is_the_moore_penrose_step(panda, jacobian_and_error):
    J, e = jacobian_and_error
    dq = PseudoInverse(panda, IkSettings()).step(J, e)
    np.testing.assert_allclose(dq, np.linalg.pinv(J) @ e, atol=1e-10)
    np.testing.assert_allclose(J @ dq, e, atol=1e-10)


def test_pinv_drops_lost_directions():
    J = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])  # rank 2
    e = np.array([1.0, 2.0, 0.5])
    dq = PseudoInverse(None, IkSettings()).step(J, e)
    np.testing.assert_allclose(dq, np.linalg.pinv(J) @ e, atol=1e-12)


def test_weighted_pinv_minimises_the_weighted_norm(panda, jacobian_and_error):
    J, e = jacobian_and_error
    method = WeightedPseudoInverse(panda, IkSettings())
    W_inv = np.diag(method.W_inv)
    expected = (
        W_inv @ J.T @ np.linalg.solve(J @ W_inv @ J.T, e)
    )  # the least-norm step in the metric W: W^-1 J^T (J W^-1 J^T)^-1
    dq = method.step(J, e)
    np.testing.assert_allclose(dq, expected, atol=1e-10)
    # W from the joint ranges: a joint of larger range moves more per unit of weight
    ranges = panda.space.upper - panda.space.lower
    np.testing.assert_allclose(method.W_inv / method.W_inv[0], ranges / ranges[0])
    # any other exact step has a larger weighted norm
    W = np.linalg.inv(W_inv)
    N = np.eye(7) - np.linalg.pinv(J) @ J
    other = dq + N @ np.random.default_rng(1).normal(size=7) * 0.1
    np.testing.assert_allclose(J @ other, e, atol=1e-10)
    assert other @ W @ other > dq @ W @ dq


def test_dls_damps_only_near_singularities(panda, jacobian_and_error):
    J, e = jacobian_and_error
    s = IkSettings(singular_threshold=0.05, max_damping=0.1, damping_error=0.1)
    method = DampedLeastSquares(panda, s)
    U, S, Vt = np.linalg.svd(J)
    J_far = U @ np.diag(np.maximum(S, 0.2)) @ Vt[:6]  # far from singular: the undamped step
    np.testing.assert_allclose(method.step(J_far, e), np.linalg.pinv(J_far) @ e, atol=1e-9)
    # near-singular: J^T (J J^T + lambda^2 I)^-1 e with Chiaverini's lambda^2
    S_near = S.copy()
    S_near[-1] = 0.01
    J_near = U @ np.diag(S_near) @ Vt[:6]
    e_big = e / np.linalg.norm(e) * 0.5  # beyond damping_error: full damping
    lam2 = (1 - (0.01 / 0.05) ** 2) * 0.1**2
    expected = J_near.T @ np.linalg.solve(J_near @ J_near.T + lam2 * np.eye(6), e_big)
    np.testing.assert_allclose(method.step(J_near, e_big), expected, atol=1e-9)
    assert method.damping(0.01**2, 0.5**2) == pytest.approx(lam2)
    assert method.damping(0.01**2, 0.01**2) == pytest.approx(lam2 * 0.01)  # faded near the target
    assert method.damping(0.06**2, 1.0) == 0.0


def _sdls_reference(J: np.ndarray, e: np.ndarray, gamma_max: float) -> np.ndarray:
    """Buss and Kim (2005), Algorithm 1, written out loop by loop."""
    U, S, Vt = np.linalg.svd(J, full_matrices=False)
    blocks = [slice(0, 3), slice(3, 6)]

    def clamp_max_abs(w, d):
        m = np.abs(w).max()
        return w if m <= d else w * (d / m)

    rho = [sum(np.linalg.norm(J[b, j]) for b in blocks) for j in range(J.shape[1])]
    dq = np.zeros(J.shape[1])
    for i in range(len(S)):
        if S[i] < 1e-6 * S[0]:
            continue
        u, v = U[:, i], Vt[i]
        alpha = u @ e
        N = sum(np.linalg.norm(u[b]) for b in blocks)
        M = sum(abs(v[j]) * rho[j] for j in range(len(v))) / S[i]
        gamma = min(1.0, N / M) * gamma_max
        dq += clamp_max_abs(alpha / S[i] * v, gamma)
    return clamp_max_abs(dq, gamma_max)


def test_sdls_matches_buss_and_kim(panda):
    rng = np.random.default_rng(4)
    method = SelectivelyDampedLeastSquares(panda, IkSettings())
    for scale in (0.01, 0.5, 3.0):  # small errors: no clamp; large ones: clamped directions
        J = Kinematics(panda).frame_jacobian(panda.space.random_configuration(rng), FLANGE, "local")
        e = rng.normal(size=6) * scale
        np.testing.assert_allclose(method.step(J, e), _sdls_reference(J, e, np.pi / 4), atol=1e-10)


def test_method_registry_and_unknown_names(panda):
    assert set(METHODS) == {"pinv", "wpinv", "dls", "sdls"}
    assert isinstance(make_method("sdls", panda, IkSettings()), SelectivelyDampedLeastSquares)
    with pytest.raises(IkMethodNotFound) as info:
        make_method("newton", panda, IkSettings())
    assert "dls" in str(info.value)
    with pytest.raises(IkMethodNotFound):
        IkSolver(panda, FLANGE, IkSettings(method="jt"))


# -- solving --------------------------------------------------------------------------------

# Solves bounded by iterations (restarts included), not by the clock: 500 iterations are
# about 50 ms on an idle machine, and the same on a loaded one.
COUNTED = {"time_budget": 60.0, "iteration_budget": 500}


@pytest.mark.parametrize("method", sorted(METHODS))
def test_every_method_solves_full_pose_targets_checked_by_fk(panda, method):
    solver = IkSolver(panda, FLANGE, IkSettings(method=method, tolerance=1e-6, **COUNTED))
    solved = 0
    for T in targets(panda, FLANGE, 12, seed=1):
        res = solver.solve(T)
        assert panda.space.within_limits(res.q)
        if res.solved:
            solved += 1
            pos, rot = pose_error(panda, res.q, FLANGE, T)
            assert np.hypot(pos, rot) <= 1e-6
            assert res.error <= 1e-6 and res.position_error == pytest.approx(pos, abs=1e-12)
    assert solved >= 10


@pytest.mark.parametrize("method", sorted(METHODS))
def test_every_method_solves_position_targets(panda, method):
    solver = IkSolver(panda, FLANGE, IkSettings(method=method, position_only=True, **COUNTED))
    for T in targets(panda, FLANGE, 8, seed=2):
        res = solver.solve(T.translation)
        assert res.solved and res.rotation_error == 0.0
        assert (
            np.linalg.norm(
                Kinematics(panda).frame_placement(res.q, FLANGE).translation - T.translation
            )
            <= 1e-5
        )


def test_tolerance_is_an_argument(panda):
    T = targets(panda, FLANGE, 1, seed=3)[0]
    loose = solve_ik(panda, T, FLANGE, tolerance=1e-2, **COUNTED)
    tight = solve_ik(panda, T, FLANGE, tolerance=1e-10, **COUNTED)
    assert loose.solved and tight.solved
    assert 1e-10 < loose.error <= 1e-2
    assert tight.error <= 1e-10
    assert loose.iterations < tight.iterations


def test_joint_limits_hold_and_restarts_use_the_budget(panda):
    T = pin.SE3(np.eye(3), np.array([1.5, 0.0, 0.5]))  # out of reach
    budget = IkSettings(time_budget=60.0, iteration_budget=300)  # the count ends it, not time
    res = IkSolver(panda, FLANGE, budget).solve(T)
    assert not res.solved
    assert res.restarts > 0
    assert res.iterations == 300
    assert panda.space.within_limits(res.q)
    single = IkSolver(panda, FLANGE, IkSettings(restarts=False, **COUNTED)).solve(T)
    assert single.restarts == 0 and single.iterations <= IkSettings().max_iterations + 1


def test_restarts_solve_what_one_attempt_cannot(panda):
    batch = targets(panda, FLANGE, 40, seed=5)
    one = IkSolver(panda, FLANGE, IkSettings(restarts=False, time_budget=60.0))
    many = IkSolver(panda, FLANGE, IkSettings(**COUNTED))
    n_one = sum(one.solve(T).solved for T in batch)
    results = [many.solve(T) for T in batch]
    assert sum(r.solved for r in results) > n_one
    assert any(r.restarts > 0 and r.solved for r in results)


def test_seed_near_the_solution_converges_in_a_few_iterations(panda):
    rng = np.random.default_rng(6)
    q_star = panda.space.random_configuration(rng)
    T = Kinematics(panda).frame_placement(q_star, FLANGE)
    seed = np.clip(q_star + 0.05, panda.space.lower, panda.space.upper)
    res = solve_ik(panda, T, FLANGE, q_seed=seed, restarts=False, time_budget=60.0)
    assert res.solved and res.iterations <= 6 and res.restarts == 0


def test_continuous_joints_and_a_dh_robot(panda):
    pr2 = Robot.from_name("pr2")  # right arm: forearm and wrist roll are continuous
    assert pr2.space.continuous.any()
    for T in targets(pr2, pr2.tip_frame, 5, seed=8):
        res = solve_ik(pr2, T, **COUNTED)
        assert res.solved
        assert np.hypot(*pose_error(pr2, res.q, pr2.tip_frame, T)) <= 1e-5
        assert np.all(np.abs(res.q[pr2.space.continuous]) <= np.pi)
    P = np.pi / 2
    stanford = robot_from_dh(
        DhTable(
            (
                DhRow(d=0.4, alpha=-P),
                DhRow(d=0.15, alpha=P),
                DhRow(kind="prismatic", d=0.3, lower=0, upper=0.5),
                DhRow(alpha=-P),
                DhRow(alpha=P),
                DhRow(d=0.1),
            ),
            "standard",
        ),
        "stanford",
    )
    for T in targets(stanford, "tool", 5, seed=9):
        res = solve_ik(stanford, T, "tool", **COUNTED)
        assert res.solved and stanford.space.within_limits(res.q)
        assert np.hypot(*pose_error(stanford, res.q, "tool", T)) <= 1e-5


def test_solver_results_are_reproducible_without_restarts(panda):
    T = targets(panda, FLANGE, 1, seed=10)[0]
    s = IkSettings(restarts=False, time_budget=60.0)  # the iteration count ends it
    a = IkSolver(panda, FLANGE, s).solve(T, panda.space.neutral())
    b = IkSolver(panda, FLANGE, s).solve(T, panda.space.neutral())
    np.testing.assert_array_equal(a.q, b.q)


def test_bad_targets_and_settings_raise(panda):
    solver = IkSolver(panda, FLANGE)
    with pytest.raises(InvalidValue):
        solver.solve(np.eye(3))
    with pytest.raises(InvalidValue):
        solver.solve(np.full((4, 4), np.nan))
    with pytest.raises(InvalidValue):
        solver.solve(np.diag([1.0, 1.0, -1.0, 1.0]))  # a reflection
    with pytest.raises(InvalidValue):
        solver.solve(np.array([0.5, 0.0, 0.5]))  # a position without position_only
    with pytest.raises(InvalidValue):
        as_target("pose", position_only=False)
    with pytest.raises(InvalidValue):
        IkSettings(tolerance=0.0)
    with pytest.raises(InvalidValue):
        IkSettings(max_iterations=0)
    with pytest.raises(InvalidValue):
        solver.solve(np.eye(4), q_seed=np.zeros(3))
