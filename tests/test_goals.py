"""Pose goals: reading them, sampling goals across families, and the outcomes of bad poses."""

from __future__ import annotations

import os
from dataclasses import replace

import numpy as np
import pytest

from planner.errors import FrameNotFound, GoalUnreachable, InvalidValue, UnknownKey
from planner.io.goal_spec import pose_goal_from_spec
from planner.io.moveit.problem import pose_goal_from_moveit
from planner.io.scene import load_scene
from planner.kinematics.kinematics import Kinematics
from planner.model.reach import point_speed_bounds
from planner.model.spatial import pose_from_xyz_rpy
from planner.planning import joint_runners, plan
from planner.planning.goal_sampling import GoalSamplingSettings
from planner.planning.goals import GoalSet, PoseGoal, TSRGoal
from planner.planning.joint_runners import order_goals
from planner.planning.problem import Problem
from planner.planning.result import PlanStatus
from planner.planning.settings import PlanSettings
from planner.planning.verify import recheck_path
from planner.world.shapes import Box
from planner.world.world import Obstacle, World
from tests.conftest import BOUNDED_ARGS, SCENES, bounded


@pytest.fixture(scope="module")
def shelf():
    return load_scene(os.path.join(SCENES, "panda_shelf.yaml"))


# Pose goals no configuration reaches free: sampling ends after this many IK attempts
# (without a count it would go on until the time limit)
ATTEMPTS = GoalSamplingSettings(max_attempts=40)


def _pose_problem(shelf, goal):
    return Problem(shelf.robot, shelf.world, shelf.problem.start, goal)


def test_pose_goal_reaches_the_pose_and_reports_families(shelf):
    robot = shelf.robot
    T = Kinematics(robot).frame_pose(shelf.problem.goal.q, "panda_hand_tcp")
    goal = PoseGoal("panda_hand_tcp", T, 1e-3, 1e-2)
    r = plan(_pose_problem(shelf, goal), bounded(seed=0))
    assert r.solved, r.message
    assert goal.satisfied_by(Kinematics(robot).frame_pose(r.path[-1], "panda_hand_tcp"))
    assert recheck_path(robot, shelf.world, r.path, step=0.005).valid
    g = r.goal
    assert g.family in g.goals_per_family
    assert sum(g.goals_per_family.values()) == g.goals_sampled >= 1
    assert g.position_error <= 1e-3 and g.orientation_error <= 1e-2
    again = plan(_pose_problem(shelf, goal), bounded(seed=0))
    assert np.array_equal(again.path, r.path)  # goal sampling is seeded too


def test_tsr_goal_ends_inside_the_region(shelf):
    robot = shelf.robot
    T = Kinematics(robot).frame_pose(shelf.problem.goal.q, "panda_hand_tcp")
    bounds = np.array([[-0.02, 0.02], [-0.05, 0.05], [0, 0], [0, 0], [0, 0], [-0.5, 0.5]])
    tsr = TSRGoal("panda_hand_tcp", T, bounds)
    r = plan(_pose_problem(shelf, tsr), bounded(seed=1))
    assert r.solved, r.message
    assert tsr.satisfied_by(Kinematics(robot).frame_pose(r.path[-1], "panda_hand_tcp"), tol=1e-3)


def test_outside_the_workspace_says_by_how_much(shelf):
    goal = PoseGoal("panda_hand_tcp", pose_from_xyz_rpy([2.5, 0, 0.5], [np.pi, 0, 0]))
    with pytest.raises(GoalUnreachable, match=r"outside the workspace: 1\.\d+ m beyond"):
        plan(_pose_problem(shelf, goal), PlanSettings())


def test_pose_reachable_only_in_collision_names_the_links(shelf):
    robot = shelf.robot
    T = Kinematics(robot).frame_pose(shelf.problem.goal.q, "panda_hand_tcp")
    block = Obstacle("block", Box((0.25, 0.25, 0.25)), T)
    world = World(shelf.world.obstacles + (block,))
    goal = PoseGoal("panda_hand_tcp", T, 1e-3, 1e-2)
    r = plan(Problem(robot, world, shelf.problem.start, goal), bounded(goal_sampling=ATTEMPTS))
    assert r.status is PlanStatus.NO_GOAL and not r.solved
    assert "in collision" in r.message and "block" in r.message


def test_no_ik_solution_within_the_attempts(shelf):
    # inside the base: within reach of the first joint, but no configuration puts the hand there
    goal = PoseGoal("panda_hand_tcp", pose_from_xyz_rpy([0.0, 0.0, 0.05], [0, 0, 0]))
    r = plan(_pose_problem(shelf, goal), bounded(goal_sampling=ATTEMPTS))
    assert r.status is PlanStatus.NO_GOAL
    assert "no IK solution" in r.message or "in collision" in r.message


def test_reading_goals_from_a_scene(shelf):
    robot = shelf.robot
    g = pose_goal_from_spec(
        robot, {"frame": "panda_hand_tcp", "xyz": [0.5, 0, 0.4], "rpy": [3.14, 0, 0]}
    )
    assert isinstance(g, PoseGoal) and not g.position_only
    p = pose_goal_from_spec(robot, {"frame": "panda_hand_tcp", "xyz": [0.5, 0, 0.4]})
    assert p.position_only
    t = pose_goal_from_spec(
        robot,
        {
            "tsr": {
                "frame": "panda_hand_tcp",
                "reference": {"xyz": [0.5, 0, 0.4]},
                "bounds": {"yaw": [-3.14, 3.14], "z": [0, 0.1]},
            }
        },
    )
    assert isinstance(t, TSRGoal) and t.bounds[5, 1] == 3.14
    alts = pose_goal_from_spec(
        robot,
        {
            "alternatives": [
                {"frame": "panda_hand_tcp", "xyz": [0.5, 0, 0.4]},
                {"frame": "panda_hand_tcp", "xyz": [0.5, 0.2, 0.4]},
            ]
        },
    )
    assert isinstance(alts, GoalSet) and len(alts.alternatives) == 2
    with pytest.raises(FrameNotFound, match="panda_hand_tcp"):
        pose_goal_from_spec(robot, {"frame": "tcp", "xyz": [0.5, 0, 0.4]})
    with pytest.raises(UnknownKey, match="position_tolerance"):
        pose_goal_from_spec(
            robot, {"frame": "panda_hand_tcp", "xyz": [0.5, 0, 0.4], "tolerance": 0.1}
        )
    with pytest.raises(InvalidValue, match="lower <= upper"):
        pose_goal_from_spec(
            robot, {"tsr": {"frame": "panda_hand_tcp", "bounds": {"x": [0.1, -0.1]}}}
        )


def test_moveit_position_and_orientation_constraints(shelf):
    robot = shelf.robot
    T = Kinematics(robot).frame_pose(shelf.problem.goal.q, "panda_hand_tcp")
    x, y, z, w = _quat(T[:3, :3])
    c = {
        "position_constraints": [
            {
                "link_name": "panda_hand_tcp",
                "constraint_region": {
                    "primitives": [{"type": "sphere", "dimensions": [0.001]}],
                    "primitive_poses": [
                        {"position": T[:3, 3].tolist(), "orientation": [0, 0, 0, 1]}
                    ],
                },
            }
        ],
        "orientation_constraints": [
            {
                "link_name": "panda_hand_tcp",
                "orientation": [x, y, z, w],
                "absolute_x_axis_tolerance": 0.01,
                "absolute_y_axis_tolerance": 0.01,
                "absolute_z_axis_tolerance": 0.01,
            }
        ],
    }
    goal = pose_goal_from_moveit(robot, [c])
    assert np.allclose(goal.pose, T, atol=1e-9) and goal.position_tolerance == 0.001
    r = plan(_pose_problem(shelf, goal), bounded(seed=2))
    assert r.solved and goal.satisfied_by(
        Kinematics(robot).frame_pose(r.path[-1], "panda_hand_tcp")
    )


def _quat(R):
    from planner.model.spatial import quat_xyzw_from_matrix

    return quat_xyzw_from_matrix(R)


def test_native_scene_with_a_pose_goal_through_the_cli(tmp_path, shelf):
    import json

    from planner.cli import main

    T = Kinematics(shelf.robot).frame_pose(shelf.problem.goal.q, "panda_hand_tcp")
    rpy = __import__("pinocchio").rpy.matrixToRpy(T[:3, :3])
    text = open(os.path.join(SCENES, "panda_shelf.yaml")).read()
    start = text.index("goal:")
    end = text.index("\n", start)
    goal = (
        f"goal: {{frame: panda_hand_tcp, xyz: {T[:3, 3].round(6).tolist()}, "
        f"rpy: {np.round(rpy, 6).tolist()}, "
        "position_tolerance: 0.001, orientation_tolerance: 0.01}"
    )
    scene = tmp_path / "pose.yaml"
    scene.write_text(text[:start] + goal + text[end:])
    out = tmp_path / "r.json"
    assert main(["plan", str(scene), *BOUNDED_ARGS, "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["solved"] and d["goal_family"] in d["goals_per_family"]
    assert d["goal_configurations"] and d["goal_position_error"] <= 1e-3


def test_pose_goals_plan_compiled_in_runs_of_doubling_checks(shelf):
    """RRT-Connect with the hierarchy plans a pose goal compiled: runs end on check counts."""
    robot = shelf.robot
    T = Kinematics(robot).frame_pose(shelf.problem.goal.q, "panda_hand_tcp")
    goal = PoseGoal("panda_hand_tcp", T, 1e-3, 1e-2)
    base = PlanSettings(seed=1)
    tiny = replace(base, goal_sampling=replace(base.goal_sampling, run_checks=20))
    calls = []
    original = joint_runners._solve_compiled

    def counting(*args, **kw):
        calls.append(kw.get("budget"))
        return original(*args, **kw)

    joint_runners._solve_compiled = counting
    try:
        r = plan(_pose_problem(shelf, goal), tiny)
    finally:
        joint_runners._solve_compiled = original
    assert r.solved, r.message
    assert len(calls) >= 2 and calls[:2] == [20, 40]  # runs of 20, 40, ... checks
    end = r.raw_path[-1] if r.raw_path is not None else r.path[-1]
    assert any(np.array_equal(end, g.q) for g in r.goal.goal_configurations)
    assert r.goal.ik_attempts > base.goal_sampling.initial_attempts  # restarts sampled more
    assert recheck_path(robot, shelf.world, r.path, step=0.005).valid
    again = plan(_pose_problem(shelf, goal), tiny)
    assert np.array_equal(again.path, r.path)  # deterministic: runs count checks


def test_order_goals_puts_the_least_point_motion_first(shelf):
    robot = shelf.robot
    start = shelf.problem.start
    r = point_speed_bounds(robot)
    far, near = start + 0.5, start + 0.01
    out = order_goals(robot, start, [far, near], r)
    np.testing.assert_array_equal(out, [near, far])
