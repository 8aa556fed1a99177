"""Cartesian paths: straight lines of the hand, partial fractions where blocked, bad input."""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin
import pytest

from planner.collision import make_checker
from planner.errors import GoalUnreachable, InvalidValue, StateInCollision
from planner.io.joint_limits import read_joint_limits
from planner.io.scene import load_scene
from planner.kinematics.ik import IkSettings, IkSolver
from planner.kinematics.kinematics import Kinematics
from planner.planning import recheck_path
from planner.trajectory import robot_limits, time_parameterize
from planner.trajectory.cartesian import (
    CartesianLine,
    CartesianSettings,
    CartesianStop,
    _Stepper,
    deviations,
    plan_cartesian,
)
from planner.world.shapes import Box
from planner.world.world import Obstacle, World
from tests.conftest import SCENES, needs_mbm

PICK = os.path.join(SCENES, "panda_pick.yaml")
HAND = "panda_hand"
DOWN = np.diag([1.0, -1.0, -1.0])  # the hand pointing down


@pytest.fixture(scope="module")
def pick():
    return load_scene(PICK)


@pytest.fixture(scope="module")
def above_can(pick):
    """A configuration with the TCP 10 cm above the grasp point of the can, pointing down."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = DOWN, [0.55, 0.0, 0.19]
    counted = IkSettings(time_budget=60.0, iteration_budget=500)  # iterations end it, not time
    sol = IkSolver(pick.robot, "panda_hand_tcp", counted).solve(T)
    assert sol.solved
    return sol.q, T


def free_directions(robot, world, q0, frame, rng, count, length=0.2):
    """Unit directions whose straight 20 cm move of `frame` is free at its end pose."""
    checker = make_checker(robot, world)
    solver = IkSolver(robot, frame, IkSettings(restarts=False, time_budget=60.0))
    T0 = Kinematics(robot).frame_pose(q0, frame)
    found = []
    while len(found) < count:
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        T = T0.copy()
        T[:3, 3] += length * d
        end = solver.solve(T, q0)
        if end.solved and checker.is_valid(end.q):
            found.append(T)
    return T0, found


def check_complete(robot, world, q0, frame, T, result):
    assert result.stop is CartesianStop.COMPLETE, result.message
    assert result.fraction == 1.0
    assert result.max_line_deviation <= 1e-3
    assert result.max_orientation_deviation <= 0.01
    end = Kinematics(robot).frame_pose(result.path[-1], frame)
    np.testing.assert_allclose(end, T, atol=1e-5)
    assert recheck_path(robot, world, result.path, step=0.005).valid


def test_straight_moves_in_the_pick_scene(pick, above_can):
    q0, _ = above_can
    robot, world = pick.robot, pick.world
    rng = np.random.default_rng(0)
    _, targets = free_directions(robot, world, q0, HAND, rng, 3)
    checker = make_checker(robot, world)
    for T in targets:
        res = plan_cartesian(robot, world, q0, HAND, [T], checker=checker)
        if res.stop is CartesianStop.COLLISION:  # the line itself may pass an obstacle
            continue
        check_complete(robot, world, q0, HAND, T, res)


@needs_mbm
@pytest.mark.parametrize("scene", ["table_pick_panda", "box_panda"])
def test_straight_20cm_moves_of_the_hand_in_mbm_scenes(mbm_suite, scene):
    """Free 20 cm lines: fraction 1, within 1 mm and 0.01 rad along the densified path."""
    problem = mbm_suite.problem(scene, mbm_suite.indices(scene)[0])
    robot, world = problem.robot, problem.world
    checker = make_checker(robot, world)
    rng = np.random.default_rng(1)
    _, targets = free_directions(robot, world, problem.start, HAND, rng, 4)
    complete = 0
    for T in targets:
        res = plan_cartesian(robot, world, problem.start, HAND, [T], checker=checker)
        if res.stop is CartesianStop.COLLISION:
            assert res.fraction < 1 and recheck_path(robot, world, res.path).valid
            continue
        check_complete(robot, world, problem.start, HAND, T, res)
        complete += 1
    assert complete >= 2


def test_a_blocked_move_reports_the_fraction_where_it_is_blocked(pick, above_can):
    """Down 20 cm onto the can: the part achieved is free, 2 mm further is not."""
    q0, T = above_can
    robot, world = pick.robot, pick.world
    down = T.copy()
    down[2, 3] -= 0.20
    res = plan_cartesian(robot, world, q0, "panda_hand_tcp", [down])
    assert res.stop is CartesianStop.COLLISION and 0.3 < res.fraction < 0.8
    assert recheck_path(robot, world, res.path, step=0.005).valid
    tcp = Kinematics(robot).frame_pose(res.path[-1], "panda_hand_tcp")
    assert tcp[2, 3] == pytest.approx(T[2, 3] - 0.2 * res.fraction, abs=1e-5)
    further = T.copy()
    further[2, 3] -= 0.2 * res.fraction + 0.002
    sol = IkSolver(robot, "panda_hand_tcp", IkSettings(restarts=False, time_budget=60.0)).solve(
        further, res.path[-1]
    )
    assert sol.solved
    fcl = make_checker(robot, world, "python-fcl")
    assert not recheck_path(robot, world, np.vstack([res.path[-1], sol.q]), checker=fcl).valid


def test_several_waypoints_with_rotation_and_the_deviation_is_measured(pick, above_can):
    q0, T = above_can
    robot = pick.robot
    a = T.copy()
    a[:3, 3] += [0.0, 0.08, 0.05]
    b = a.copy()
    b[:3, :3] = a[:3, :3] @ pin.exp3(np.array([0.0, 0.0, 0.6]))
    b[:3, 3] += [-0.05, 0.0, 0.0]
    res = plan_cartesian(robot, World(), q0, "panda_hand_tcp", [a, b])
    assert res.complete and res.max_line_deviation <= 1e-3
    assert res.max_orientation_deviation <= 0.01
    np.testing.assert_allclose(
        Kinematics(robot).frame_pose(res.path[-1], "panda_hand_tcp"), b, atol=1e-5
    )


def test_a_rotation_past_the_wrist_limit_stops_at_the_joint_limit(pick, above_can):
    q0, T = above_can
    turns = []  # 4 x 2 rad about the tool axis: past q7's range of 5.9 rad
    for k in range(1, 5):
        turn = T.copy()
        turn[:3, :3] = T[:3, :3] @ pin.exp3(np.array([0.0, 0.0, 2.0 * k]))
        turns.append(turn)
    res = plan_cartesian(pick.robot, World(), q0, "panda_hand_tcp", turns)
    assert res.stop in (CartesianStop.JOINT_LIMIT, CartesianStop.JUMP) and res.fraction < 1
    space = pick.robot.space
    assert np.all(res.path >= space.lower - 1e-9) and np.all(res.path <= space.upper)


def test_cartesian_paths_are_time_parameterisable(pick, above_can):
    q0, T = above_can
    robot, world = pick.robot, pick.world
    down = T.copy()
    down[2, 3] -= 0.10
    res = plan_cartesian(robot, world, q0, "panda_hand_tcp", [down])
    assert res.complete
    lim = robot_limits(
        robot, read_joint_limits(os.path.join(SCENES, "limits", "panda_joint_limits.yaml"))
    )
    traj = time_parameterize(robot, res.path, lim, world=world)
    s = traj.sample(traj.times(0.001))
    assert np.abs(s.velocities / lim.velocity).max() <= 1 + 1e-9
    assert recheck_path(robot, world, s.positions, step=0.005).valid
    kin = Kinematics(robot)
    xy = np.array([kin.frame_pose(q, "panda_hand_tcp")[:2, 3] for q in s.positions[::5]])
    assert np.abs(xy - T[:2, 3]).max() <= 1e-3  # the blends keep the hand on the line


def test_bad_input(pick, above_can):
    q0, T = above_can
    robot, world = pick.robot, pick.world
    far = T.copy()
    far[:3, 3] = [3.0, 0.0, 0.5]
    with pytest.raises(GoalUnreachable, match="outside the workspace"):
        plan_cartesian(robot, world, q0, "panda_hand_tcp", [far])
    bad = T.copy()
    bad[0, 3] = np.nan
    with pytest.raises(InvalidValue, match="NaN"):
        plan_cartesian(robot, world, q0, "panda_hand_tcp", [bad])
    with pytest.raises(InvalidValue, match="transforms"):
        plan_cartesian(robot, world, q0, "panda_hand_tcp", [np.eye(3)])
    block = World(
        (Obstacle("block", Box((0.05, 0.05, 0.05)), Kinematics(robot).frame_pose(q0, HAND)),)
    )
    with pytest.raises(StateInCollision, match="block"):
        plan_cartesian(robot, block, q0, "panda_hand_tcp", [T])
    with pytest.raises(InvalidValue, match="max_step"):
        CartesianSettings(max_step=0)


def test_deviation_measure_sees_a_chord_that_leaves_the_line(pick, above_can):
    q0, T = above_can
    robot = pick.robot
    down = T.copy()
    down[2, 3] -= 0.05
    res = plan_cartesian(robot, World(), q0, HAND, [down])
    kin = Kinematics(robot)
    stepper = _Stepper(robot, World(), make_checker(robot, World()), robot.frame_id(HAND),
                       CartesianSettings())  # fmt: skip
    poses = np.array([kin.frame_pose(res.path[0], HAND), kin.frame_pose(res.path[-1], HAND)])
    line = CartesianLine(poses, 0.1)
    mid = res.path[len(res.path) // 2]
    straight, _ = deviations(stepper, line, res.path, np.linspace(0, line.length, len(res.path)))
    bent = np.array([res.path[0], mid + 0.05, res.path[-1]])
    off, _ = deviations(stepper, line, bent, np.array([0.0, 0.5, 1.0]) * line.length)
    assert off > 1e-3 > straight
