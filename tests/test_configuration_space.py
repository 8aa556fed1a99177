"""The configuration space: circles against brute force and Pinocchio, the map to Pinocchio's q,
checks of user configurations that name the joint, named states, immutability."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pinocchio as pin
import pytest

from planner import ConfigurationSpace
from planner.errors import InvalidValue, JointLimitViolation, JointNotFound, PlannerWarning
from planner.model.robot import Robot

TWO_PI = 2.0 * np.pi


@pytest.fixture(scope="module")
def pr2():
    """PR2's torso and right arm: one prismatic joint, two continuous (forearm and wrist roll)."""
    robot = Robot.from_name("pr2", group="right_arm_and_torso")
    kinds = [j.kind for j in robot.joints]
    assert kinds[0] == "prismatic" and kinds.count("continuous") == 2
    return robot


def _wide(space: ConfigurationSpace, rng: np.random.Generator, n: int) -> np.ndarray:
    """n configurations within the limits, continuous joints anywhere in [-3 pi, 3 pi]."""
    Q = rng.uniform(space.sampling_lower, space.sampling_upper, (n, space.dof))
    Q[:, space.continuous] = rng.uniform(-3 * np.pi, 3 * np.pi, (n, space.continuous.sum()))
    return Q


def test_the_space_holds_the_joint_table_of_the_robot(pr2):
    space = pr2.space
    assert space.dof == pr2.dof == 8 and list(space.names) == pr2.joint_names
    assert space.joints == pr2.joints
    i = pr2.joint_names.index("r_wrist_roll_joint")
    assert space.continuous[i] and space.lower[i] == -np.inf and space.upper[i] == np.inf
    assert space.sampling_lower[i] == -np.pi and space.sampling_upper[i] == np.pi
    assert not space.same_as_pin and space.nq == pr2.model.nq == 10  # two (cos, sin) pairs
    assert Robot.from_name("panda").space.same_as_pin


def test_difference_is_the_shortest_way_round_by_brute_force(pr2, rng):
    space = pr2.space
    A, B = _wide(space, rng, 200), _wide(space, rng, 200)
    D = space.difference(A, B)
    cont = space.continuous
    np.testing.assert_array_equal(D[:, ~cont], B[:, ~cont] - A[:, ~cont])
    turns = np.arange(-4, 5) * TWO_PI
    for a, b, d in zip(A[:, cont].ravel(), B[:, cont].ravel(), D[:, cont].ravel(), strict=True):
        candidates = b - a + turns  # every way from a to b
        assert abs(d) == pytest.approx(np.abs(candidates).min(), abs=1e-12)
        assert np.abs(candidates - d).min() == pytest.approx(0.0, abs=1e-12)  # one of them
        assert -np.pi <= d < np.pi
    for a, b, d in zip(A, B, D, strict=True):  # Pinocchio's difference on (cos, sin) agrees
        truth = pin.difference(pr2.model, space.q_pin(a), space.q_pin(b))
        np.testing.assert_allclose(d, truth, atol=1e-9)


def test_wrap_moves_continuous_joints_by_whole_turns_into_minus_pi_pi(pr2, rng):
    space = pr2.space
    Q = _wide(space, rng, 200)
    W = space.wrap(Q)
    cont = space.continuous
    np.testing.assert_array_equal(W[:, ~cont], Q[:, ~cont])
    assert np.all(W[:, cont] >= -np.pi) and np.all(W[:, cont] < np.pi)
    turns = (Q[:, cont] - W[:, cont]) / TWO_PI
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-9)
    np.testing.assert_allclose(space.difference(Q, W), 0.0, atol=1e-9)


def test_q_pin_is_pinocchios_configuration_and_q_from_pin_its_inverse(pr2, rng):
    space = pr2.space
    q0 = pin.neutral(pr2.model)  # continuous joints at (cos, sin) = (1, 0), the others at 0
    for q in _wide(space, rng, 50):
        qp = space.q_pin(q)
        assert qp.shape == (space.nq,)
        np.testing.assert_allclose(qp, pin.integrate(pr2.model, q0, q), atol=1e-12)
        back = space.q_from_pin(qp)
        np.testing.assert_allclose(space.difference(q, back), 0.0, atol=1e-12)
        assert np.all(np.abs(back[space.continuous]) <= np.pi)
    panda = Robot.from_name("panda").space
    q = panda.neutral()
    assert panda.q_pin(q) is q  # no continuous joint: no copy on the hot path
    np.testing.assert_array_equal(panda.q_from_pin(q), q)


def test_neutral_and_samples_lie_within_the_limits(pr2, rng):
    space = pr2.space
    q = space.neutral()
    assert space.within_limits(q) and np.all(q[space.continuous] == 0.0)
    samples = np.array([space.random_configuration(rng) for _ in range(100)])
    assert all(space.within_limits(s) for s in samples)
    assert np.all(np.abs(samples[:, space.continuous]) <= np.pi)


def test_checks_of_user_configurations_name_the_joint(panda):
    space = panda.space
    q = space.neutral()
    q[3] = 1.0  # panda_joint4 must be negative
    assert space.limit_violation(q) == (3, 1.0) and not space.within_limits(q)
    with pytest.raises(JointLimitViolation, match=r"start: joint 'panda_joint4' = 1.0 is outside"):
        space.check_configuration(q, "start")
    with pytest.raises(InvalidValue, match=r"expected 7 values \(panda_joint1, .*got 6"):
        space.check_configuration([0.0] * 6, "start")
    with pytest.raises(InvalidValue, match="not a vector of numbers"):
        space.as_configuration(["a"] * 7, "goal")
    bad = space.neutral()
    bad[2] = np.nan
    with pytest.raises(InvalidValue, match=r"goal: non-finite value for joint\(s\) panda_joint3"):
        space.check_configuration(bad, "goal")


def test_configurations_from_names(panda):
    space = panda.space
    names = list(space.names)
    q = space.configuration_from_names(names[::-1], list(range(7))[::-1], "goal")
    np.testing.assert_array_equal(q, np.arange(7.0))
    with pytest.raises(InvalidValue, match=r"goal: no value for joint\(s\) panda_joint2"):
        space.configuration_from_names(["panda_joint1"], [0.0], "goal")
    # a locked finger is accepted and ignored; joints not named keep the base's values
    q = space.configuration_from_names(
        ["panda_finger_joint1", "panda_joint2"], [0.04, -0.5], "start", base=space.neutral()
    )
    assert q[1] == -0.5 and q[0] == space.neutral()[0]
    with pytest.raises(JointNotFound, match="elbow"):
        space.configuration_from_names(["elbow"], [0.0], "start", base=q)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PlannerWarning)
        space.configuration_from_names(["wheel"], [1.0], "start", base=q, ignore_unknown=True)
    assert "start: ignoring joint(s) this robot does not have: wheel" in str(caught[0].message)
    with pytest.raises(InvalidValue, match="2 joint names but 1 positions"):
        space.configuration_from_names(["a", "b"], [0.0], "start")


def test_values_just_outside_a_limit_are_clamped_with_a_warning(panda):
    space = panda.space
    q = space.neutral()
    q[6] = space.upper[6] + 3e-5
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PlannerWarning)
        fixed = space.clamp_near_limits(q, "goal")
    assert fixed[6] == space.upper[6] and "goal: clamped onto the joint limits" in str(
        caught[0].message
    )
    q[6] = space.upper[6] + 2e-4  # beyond the tolerance: left for the check to reject
    assert space.clamp_near_limits(q, "goal") is q


def test_named_states_come_from_the_srdf(panda):
    q = panda.space.named_state("default")
    assert q[3] == pytest.approx(-2.35619)
    with pytest.raises(InvalidValue, match="named state 'folded': not in the SRDF; known: default"):
        panda.space.named_state("folded")


def test_the_space_is_immutable_and_shared_by_derived_robots(panda):
    space = panda.space
    with pytest.raises(dataclasses.FrozenInstanceError):
        space.nq = 3  # type: ignore[misc]
    for a in (space.lower, space.upper, space.continuous, space.sampling_lower):
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 0
    assert panda.with_collision_geometry([]).space is space
