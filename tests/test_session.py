"""A planning session: one checker for many queries, rebuilt when the world changes."""

from __future__ import annotations

import os

import numpy as np
import pytest

from planner.errors import InvalidValue, UnknownName
from planner.io.scene import load_scene
from planner.kinematics.kinematics import Kinematics
from planner.planning import PlanSettings, recheck_path
from planner.planning.session import PlanningSession
from planner.world import Box, Obstacle
from tests.conftest import SCENES

SETTINGS = PlanSettings(seed=1, time_limit=float("inf"), check_budget=200_000)


@pytest.fixture(scope="module")
def shelf():
    return load_scene(os.path.join(SCENES, "panda_shelf.yaml"))


def test_queries_share_the_checker_and_plan_certified_paths(shelf):
    p = shelf.problem
    session = PlanningSession.of(p, SETTINGS)
    first = session.plan(p.start, p.goal.q)
    checker = session.checker()
    back = session.plan(p.goal.q, p.start)
    assert session.checker() is checker
    for r in (first, back):
        assert r.solved and r.certified
        assert recheck_path(shelf.robot, session.world, r.path, step=0.005).valid
    assert session.verify(first.path).certified


def test_an_obstacle_added_moved_and_removed_changes_the_answers(shelf):
    p = shelf.problem
    session = PlanningSession.of(p, SETTINGS)
    qa, qb = p.start, p.start.copy()
    qb[0] -= 0.5  # a free sweep of the first joint
    motion = np.array([qa, qb])
    assert session.verify(motion).certified
    checker = session.checker()
    mid = Kinematics(shelf.robot).frame_pose(0.5 * (qa + qb), "panda_hand_tcp")
    block = Obstacle("block", Box((0.06, 0.06, 0.06)), mid)
    session.add_obstacle(block)  # in the hand's way
    assert session.checker() is not checker  # rebuilt for the new world
    assert not session.verify(motion).certified
    around = session.plan(qa, qb)
    assert around.solved and len(around.raw_path) > 2
    assert recheck_path(shelf.robot, session.world, around.path, step=0.005).valid
    away = mid.copy()
    away[:3, 3] += [0.0, 0.0, 2.0]
    session.move_obstacle("block", away)
    assert session.verify(motion).certified
    session.remove_obstacle("block")
    assert len(session.world.obstacles) == len(p.world.obstacles)
    with pytest.raises(UnknownName):
        session.move_obstacle("block", away)


def test_a_problem_of_another_world_is_refused(shelf):
    session = PlanningSession(shelf.robot)
    with pytest.raises(InvalidValue, match="another robot or world"):
        session.plan_problem(shelf.problem)
