"""The compiled RRT-Connect: exact verdicts, OMPL's behaviour, seeds, budgets and deadlines."""

from __future__ import annotations

import os

import numpy as np
import pytest

from planner.collision import CoalChecker, make_checker
from planner.io.scene import load_scene
from planner.kinematics.ik import IkSettings, IkSolver
from planner.kinematics.kinematics import Kinematics
from planner.model.reach import expected_point_motion, point_speed_bounds
from planner.planning import plan, rrt_connect
from planner.planning.motion import SegmentValidator
from planner.planning.ompl import JointSpace, plan_segment, seed_ompl
from planner.planning.planners import POINT_MOTION_RANGE, RRTConnectSettings
from planner.planning.result import PlanStatus
from planner.planning.settings import OMPL_EXPLORATION, Exploration, PlanSettings
from planner.planning.verify import recheck_path
from tests.conftest import SCENES, bounded

STEP = 0.03  # [m] planning step of these tests


@pytest.fixture(scope="module")
def shelf():
    return load_scene(os.path.join(SCENES, "panda_shelf.yaml"))


@pytest.fixture(scope="module")
def checker(shelf):
    return make_checker(shelf.robot, shelf.world, hierarchy=True)


def _solve(problem, checker, seed, **kw):
    robot = problem.robot
    kw.setdefault("deadline", np.inf)
    return rrt_connect.solve(
        checker,
        problem.start,
        problem.goal.q,
        speed_bounds=point_speed_bounds(robot),
        step=STEP,
        reach=POINT_MOTION_RANGE / expected_point_motion(robot),
        seed=seed,
        **kw,
    )


EXPLORATIONS = [
    OMPL_EXPLORATION,
    Exploration(),
    Exploration(tree_ratio=0.5, direct=True, grow_connect=True),
]


@pytest.mark.parametrize("exploration", EXPLORATIONS)
def test_every_motion_of_the_tree_path_passes_the_exact_check_alone(shelf, checker, exploration):
    exact = CoalChecker(shelf.robot, shelf.world)
    segments = SegmentValidator(shelf.robot, exact.is_valid, STEP)
    checker.exact_checks = 0
    sol = _solve(shelf.problem, checker, seed=3, exploration=exploration)
    assert sol.path is not None and len(sol.path) >= 2
    assert np.array_equal(sol.path[0], shelf.problem.start)
    assert np.allclose(sol.path[-1], shelf.problem.goal.q)
    assert checker.exact_checks > 0  # the call back into the exact check was used
    for a, b in zip(sol.path[:-1], sol.path[1:], strict=True):
        assert segments.check(a, b)
    reach = POINT_MOTION_RANGE / expected_point_motion(shelf.robot)
    assert np.linalg.norm(np.diff(sol.path, axis=0), axis=1).max() <= reach + 1e-9


def test_same_seed_same_path_other_seed_other_path(shelf, checker):
    a, b, c = (_solve(shelf.problem, checker, seed=s) for s in (5, 5, 6))
    assert np.array_equal(a.path, b.path) and a.iterations == b.iterations
    assert not np.array_equal(a.path, c.path)


def test_a_check_budget_or_a_past_deadline_stops_it(shelf, checker):
    checker.checks = 0
    sol = _solve(shelf.problem, checker, seed=0, budget=50)
    assert sol.path is None and 50 <= checker.checks < 50 + 400  # at most one motion past it
    sol = _solve(shelf.problem, checker, seed=0, deadline=-np.inf)
    assert sol.path is None and sol.iterations == 0
    r = plan(shelf.problem, PlanSettings(check_budget=50, simplify=False))
    assert r.status is PlanStatus.TIMEOUT and "50 collision checks" in r.message


def test_it_explores_as_omples_rrt_connect_does(shelf, checker):
    """Same algorithm, other random numbers: the checks per solve match in the median."""
    robot, problem = shelf.robot, shelf.problem
    reach = POINT_MOTION_RANGE / expected_point_motion(robot)
    r = point_speed_bounds(robot)
    compiled, ompl = [], []
    for seed in range(12):
        checker.checks = 0
        assert _solve(problem, checker, seed).path is not None
        compiled.append(checker.checks)
        checker.checks = 0
        seed_ompl(seed)
        segments = SegmentValidator(robot, checker.is_valid, STEP, speed_bounds=r)
        js = JointSpace(robot)
        path = plan_segment(
            js, checker.is_valid, segments, problem.start, problem.goal.q, 60.0, range=reach
        )
        assert path is not None
        ompl.append(checker.checks)
    ratio = np.median(compiled) / np.median(ompl)
    assert 0.5 < ratio < 2.0, (compiled, ompl)


def test_the_direct_motion_is_tried_first(shelf, checker):
    q = shelf.problem.start
    goal = q.copy()
    goal[0] += 0.05  # a short free motion
    exact = CoalChecker(shelf.robot, shelf.world)
    assert SegmentValidator(shelf.robot, exact.is_valid, STEP).check(q, goal)
    direct = rrt_connect.solve(
        checker,
        q,
        goal,
        speed_bounds=point_speed_bounds(shelf.robot),
        step=STEP,
        reach=0.01,  # shorter than the motion: a tree would need several extensions
        seed=0,
        deadline=np.inf,
        exploration=Exploration(direct=True),
    )
    assert direct.iterations == 0 and len(direct.path) == 2
    assert np.array_equal(direct.path[0], q) and np.array_equal(direct.path[1], goal)


def test_plan_uses_it_by_default_and_ompl_when_asked(shelf):
    fast = plan(shelf.problem, bounded(seed=1, simplify=False))
    ompl = RRTConnectSettings(compiled=False)
    slow = plan(shelf.problem, bounded(seed=1, simplify=False, planner_settings=ompl))
    for r in (fast, slow):
        assert r.solved
        check = recheck_path(shelf.robot, shelf.world, r.path, step=0.005, backend="python-fcl")
        assert check.valid, check.pairs
    assert fast.graph.states >= 2 and fast.graph.motions == fast.graph.states - 2
    assert not np.array_equal(fast.raw_path, slow.raw_path)  # other random numbers


def test_a_segment_that_fails_certification_is_repaired_compiled():
    """A 5 mm board that 15 cm steps miss: the straight segment fails the certificate and
    the compiled repair plans around the board; every piece is certified and re-checks."""
    from planner.kinematics.kinematics import Kinematics
    from planner.model.robot import Robot
    from planner.model.spatial import pose_from_xyz_rpy
    from planner.planning.joint_runners import MotionChecks, SolveJob, certify_segments
    from planner.planning.pipeline import Run
    from planner.planning.problem import Problem
    from planner.planning.settings import MotionCheckSettings
    from planner.world.shapes import Box
    from planner.world.world import Obstacle, World

    robot = Robot.from_name("panda")
    qa = np.array([-0.4, 0.3, 0.0, -1.8, 0.0, 2.1, 0.785])
    qb = qa.copy()
    qb[0] = 0.4
    tip = Kinematics(robot).frame_pose(0.5 * (qa + qb), "panda_hand_tcp")[:3, 3]
    board = Obstacle("board", Box((0.3, 0.005, 0.02)), pose_from_xyz_rpy(tip, [0, 0, 0]))
    world = World((board,))
    problem = Problem(robot, world, qa, qb)
    settings = PlanSettings(motion=MotionCheckSettings(planning_step=0.15))
    checker = make_checker(robot, world, hierarchy=True)
    ps = RRTConnectSettings()
    checks = MotionChecks(problem, settings, checker, ps)
    assert checks.compiled and not checks.fine.check(qa, qb)
    run = Run(problem, settings, checker, checks.planning_step, checks.verify_step, True)
    job = SolveJob(problem, settings, checker, checks, run, JointSpace(robot), None, ps)
    path, repaired = certify_segments(job, np.array([qa, qb]))
    assert repaired == 1 and path is not None and len(path) > 2
    assert np.array_equal(path[0], qa) and np.array_equal(path[-1], qb)
    assert all(checks.fine.check(a, b) for a, b in zip(path[:-1], path[1:], strict=True))
    check = recheck_path(robot, world, path, step=0.005, backend="python-fcl")
    assert check.valid, check.pairs


def test_several_goal_roots_end_the_path_on_one_of_them(shelf, checker):
    """A goal tree with several roots (a pose goal's configurations): the path ends on one."""
    robot, problem = shelf.robot, shelf.problem
    T = Kinematics(robot).frame_placement(problem.goal.q, "panda_hand_tcp")
    solver = IkSolver(robot, "panda_hand_tcp", IkSettings(time_budget=60.0, iteration_budget=3000))
    rng = np.random.default_rng(0)
    goals = [problem.goal.q]
    while len(goals) < 4:
        res = solver.solve(T, robot.space.random_configuration(rng))
        if res.solved and checker.is_valid(res.q):
            goals.append(res.q)
    goals = np.array(goals[::-1])  # the MBM-like original goal last
    exact = CoalChecker(robot, shelf.world)
    segments = SegmentValidator(robot, exact.is_valid, STEP)
    reach = POINT_MOTION_RANGE / expected_point_motion(robot)
    for seed in (1, 2):
        sol = rrt_connect.solve(
            checker,
            problem.start,
            goals,
            speed_bounds=point_speed_bounds(robot),
            step=STEP,
            reach=reach,
            seed=seed,
            deadline=np.inf,
        )
        assert sol.path is not None and sol.goal_tree >= len(goals)
        assert any(np.array_equal(sol.path[-1], g) for g in goals)  # bit-exact root
        for a, b in zip(sol.path[:-1], sol.path[1:], strict=True):
            assert segments.check(a, b)
    # one root: the same call as a joint goal
    one = rrt_connect.solve(
        checker,
        problem.start,
        goals[-1:],
        speed_bounds=point_speed_bounds(robot),
        step=STEP,
        reach=reach,
        seed=5,
        deadline=np.inf,
    )
    assert np.array_equal(one.path, _solve(problem, checker, seed=5).path)
