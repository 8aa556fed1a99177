"""Evidence of what separates start and goal on a constraint manifold (real scene, real checks)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from planner.collision import make_checker
from planner.io.scene import load_scene
from planner.planning.manifold import Manifold, ProjectionSettings, Projector
from planner.planning.separation import explore_separation
from tests.conftest import SCENES


@pytest.fixture(scope="module")
def glass():
    spec = load_scene(os.path.join(SCENES, "panda_glass_upright.yaml"))
    return spec, make_checker(spec.problem.robot, spec.problem.world)


def _explore(spec, checker, start, goal, seed=0):
    robot = spec.problem.robot
    cone = spec.problem.constraints[0]
    projector = Projector(Manifold(robot, cone, slack=False), ProjectionSettings(tolerance=1e-4))
    return explore_separation(
        projector,
        start,
        goal,
        valid=checker.is_valid,
        segment_valid=lambda a, b: all(
            checker.is_valid(a + t * (b - a)) for t in np.linspace(0, 1, 12)
        ),
        colliding=checker.colliding_pairs,
        joint_names=robot.joint_names,
        steps=40,
        seed=seed,
    )


def test_exploration_counts_its_causes_and_is_deterministic(glass):
    spec, checker = glass
    p = spec.problem
    a = _explore(spec, checker, p.start, p.goal.q)
    b = _explore(spec, checker, p.start, p.goal.q)
    assert a == b
    for end in (a.start, a.goal):
        assert end.reached >= 1 and end.spread >= 0.0
        # every step is either kept or blocked with a named cause
        assert end.reached - 1 + sum(end.blocked.values()) <= 40
        assert all(
            c == "tolerance" or c.startswith("joint limit ") or c.startswith("collision")
            for c in end.blocked
        )
    assert "start" in a.message() or "connected" in a.message()


def test_nearby_ends_are_found_connected(glass):
    spec, checker = glass
    p = spec.problem
    s = _explore(spec, checker, p.start, p.start.copy())
    assert s.connected and "ran out of time" in s.message()
