"""Planning: verified paths, determinism, every planner, clear errors, continuous joints."""

from __future__ import annotations

import os

import numpy as np
import pytest

from planner.collision import CoalChecker, make_checker
from planner.errors import (
    InvalidValue,
    JointLimitViolation,
    PlannerNotFound,
    PlannerWarning,
    StateInCollision,
    UnknownKey,
)
from planner.io.scene import load_scene
from planner.kinematics.kinematics import Kinematics
from planner.model.spatial import pose_from_xyz_rpy
from planner.planning import plan
from planner.planning.planners import PLANNERS, RRTConnectSettings, settings_from_mapping
from planner.planning.problem import Problem
from planner.planning.result import PlanStatus
from planner.planning.settings import PlanSettings
from planner.planning.verify import recheck_path
from planner.world.shapes import Box
from planner.world.world import Obstacle, World
from tests.conftest import CHECK_BUDGET, SCENES, bounded


@pytest.fixture(scope="module")
def shelf():
    return load_scene(os.path.join(SCENES, "panda_shelf.yaml"))


@pytest.fixture(scope="module")
def shelf_result(shelf):
    return plan(shelf.problem, bounded(seed=1))


def test_bundled_scene_is_solved_and_every_path_passes_the_independent_recheck(shelf, shelf_result):
    r = shelf_result
    assert r.solved and r.status is PlanStatus.SOLVED
    assert np.array_equal(r.path[0], shelf.problem.start)
    assert np.array_equal(r.path[-1], shelf.problem.goal.q)
    assert r.joint_names == tuple(shelf.robot.joint_names)
    assert r.path_length <= r.raw_path_length + 1e-9
    for path in (r.path, r.raw_path):
        check = recheck_path(shelf.robot, shelf.world, path, step=0.005, backend="python-fcl")
        assert check.valid, check.pairs
    d = r.to_dict()
    for key in (
        "solved",
        "planner",
        "planning_time",
        "simplify_time",
        "joint_names",
        "path",
        "path_length",
        "validity_checks",
    ):
        assert key in d


def test_same_seed_same_path_whatever_ran_before(shelf, shelf_result):
    other = plan(shelf.problem, bounded(seed=2))
    again = plan(shelf.problem, bounded(seed=1))
    assert np.array_equal(again.path, shelf_result.path)
    assert np.array_equal(again.raw_path, shelf_result.raw_path)
    assert not np.array_equal(other.raw_path, shelf_result.raw_path)


def _easy_problem(robot):
    wall = Obstacle("wall", Box((0.05, 0.6, 0.5)), pose_from_xyz_rpy([0.55, 0.0, 0.3], [0, 0, 0]))
    start = np.array([-0.9, 0.2, 0.0, -1.9, 0.0, 2.1, 0.785])
    goal = np.array([0.9, 0.2, 0.0, -1.9, 0.0, 2.1, 0.785])
    return Problem(robot, World((wall,)), start, goal, name="easy")


# Optimizing planners spend their whole check budget: a small one (BIT* and AORRTC compute
# much per check, 12,000 checks take them about 2 s); the others stop at their first path.
OPTIMIZING_CHECKS = {"BITstar": 12_000, "AORRTC": 12_000}


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_every_registered_planner_returns_a_verified_path(panda, name):
    problem = _easy_problem(panda)
    checks = OPTIMIZING_CHECKS.get(name, 60_000) if PLANNERS[name].optimizing else CHECK_BUDGET
    r = plan(problem, bounded(planner=name, checks=checks))
    assert r.solved, f"{name}: {r.message}"
    assert recheck_path(panda, problem.world, r.path, step=0.005).valid


def test_unknown_planner_lists_the_known_ones():
    with pytest.raises(PlannerNotFound, match="RRTConnect"):
        PlanSettings(planner="RRTConect")


def test_planner_settings_are_typed():
    s = settings_from_mapping("RRTConnect", {"range": 0.5})
    assert s == RRTConnectSettings(range=0.5)
    with pytest.raises(UnknownKey, match="range"):
        settings_from_mapping("RRTConnect", {"rang": 0.5})
    with pytest.raises(InvalidValue, match="number"):
        settings_from_mapping("RRT", {"goal_bias": "high"})


def test_start_in_collision_names_the_pair(panda):
    problem = _easy_problem(panda)
    hand = Kinematics(panda).frame_pose(problem.start, "panda_hand")[:3, 3]
    block = Obstacle("block", Box((0.1, 0.1, 0.1)), pose_from_xyz_rpy(hand, [0, 0, 0]))
    bad = Problem(panda, World(problem.world.obstacles + (block,)), problem.start, problem.goal.q)
    with pytest.raises(StateInCollision, match=r"start is in collision: .*block"):
        plan(bad, PlanSettings())


def test_goal_outside_limits_names_joint_and_limits(panda):
    problem = _easy_problem(panda)
    goal = problem.goal.q.copy()
    goal[5] = 4.0
    with pytest.raises(JointLimitViolation, match=r"goal: joint 'panda_joint6' = 4.0 is outside"):
        plan(Problem(panda, problem.world, problem.start, goal), PlanSettings())


def test_bad_vectors_and_settings(panda):
    problem = _easy_problem(panda)
    with pytest.raises(InvalidValue, match="expected 7 values"):
        Problem(panda, problem.world, problem.start[:6], problem.goal.q)
    with pytest.raises(InvalidValue, match="non-finite"):
        Problem(panda, problem.world, problem.start, np.full(7, np.nan))
    with pytest.raises(InvalidValue, match="time_limit"):
        PlanSettings(time_limit=0)
    with pytest.raises(InvalidValue, match="seed"):
        PlanSettings(seed=-1)


def test_no_path_within_the_budget_is_a_status_not_an_error(shelf):
    r = plan(shelf.problem, bounded(checks=20))
    assert r.status is PlanStatus.TIMEOUT and not r.solved
    assert r.path.shape == (0, shelf.robot.dof)
    assert "20 collision checks" in r.message
    assert r.planning_checks < 200  # the solve stopped at its budget (plus the last motion)


class _Exploding(CoalChecker):
    """A checker that raises inside the OMPL callback after a few calls."""

    def is_valid(self, q):
        if self.checks > 50:
            raise RuntimeError("checker exploded")
        return super().is_valid(q)


@pytest.mark.parametrize("name", ["RRTConnect", "PRM"])
def test_exception_in_a_callback_is_raised_not_a_crash(panda, name):
    problem = _easy_problem(panda)
    with pytest.raises(RuntimeError, match="exploded"):
        plan(
            problem,
            bounded(planner=name),
            checker=_Exploding(panda, problem.world),
        )


def test_continuous_joints_take_the_short_way_round():
    from planner.model.robot import Robot

    pr2 = Robot.from_name("pr2")  # right arm: forearm and wrist roll are continuous
    i = pr2.joint_names.index("r_wrist_roll_joint")
    start = pr2.space.neutral()
    start[i] = 3.0
    goal = start.copy()
    goal[i] = -3.0
    r = plan(Problem(pr2, World(), start, goal), bounded())
    assert r.solved
    assert r.path_length == pytest.approx(2 * np.pi - 6.0, abs=1e-6)
    assert np.all(np.abs(r.path[:, i]) <= np.pi + 1e-9)
    assert recheck_path(pr2, World(), r.path, checker=make_checker(pr2, World())).valid


def test_prismatic_torso_moves_along_the_path():
    from planner.model.robot import Robot

    tiago = Robot.from_name("tiago")  # no SRDF: adjacent links are not checked against each other
    start = tiago.space.neutral()
    goal = start.copy()
    goal[0] = 0.9 * tiago.space.upper[0]
    goal[2] += 0.5
    r = plan(Problem(tiago, World(), start, goal), bounded())
    assert r.solved and tiago.joints[0].kind == "prismatic"
    assert r.path[-1, 0] == pytest.approx(goal[0])


def test_kpiece_on_a_space_with_continuous_joints_and_informed_planners_refused():
    from planner.model.robot import Robot

    pr2 = Robot.from_name("pr2")
    start = pr2.space.neutral()
    goal = start.copy()
    goal[0] += 0.5
    goal[6] = 3.0
    problem = Problem(pr2, World(), start, goal)
    assert plan(problem, bounded(planner="KPIECE1")).solved
    with pytest.raises(InvalidValue, match="informed sampling.*r_forearm_roll_joint"):
        plan(problem, PlanSettings(planner="BITstar"))


def test_values_just_outside_a_limit_are_clamped_with_a_warning_farther_ones_are_errors(panda):
    problem = _easy_problem(panda)
    goal = problem.goal.q.copy()
    goal[6] = panda.space.upper[6] + 3e-5  # float rounding of a captured state
    with pytest.warns(PlannerWarning, match=r"goal: clamped onto the joint limits.*panda_joint7"):
        clamped = Problem(panda, problem.world, problem.start, goal)
    assert clamped.goal.q[6] == panda.space.upper[6]
    goal[6] = panda.space.upper[6] + 2e-4  # beyond the tolerance: kept, and rejected with digits
    far = Problem(panda, problem.world, problem.start, goal)
    with pytest.raises(JointLimitViolation, match=repr(float(goal[6]))):
        plan(far, PlanSettings())
