"""Evidence of what separates start and goal on a constraint manifold (real scene, real checks)."""

from __future__ import annotations

import os
from dataclasses import replace

import numpy as np
import pytest

from planner.collision import make_checker
from planner.io.scene import load_scene, plan_settings
from planner.planning.constrained import _probe
from planner.planning.manifold import Manifold, ProjectionSettings, Projector
from planner.planning.separation import (
    EndExploration,
    ObstacleProbe,
    Separation,
    explore_separation,
)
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


def test_blocking_obstacles_rank_the_named_obstacles_by_rejections():
    start = EndExploration("start", 10, 1.0, {"collision panda_link7-wall-a": 5, "tolerance": 9})
    goal = EndExploration(
        "goal", 4, 0.5, {"collision base-panda_hand": 3, "collision panda_link5-wall-a": 1}
    )
    found = Separation(start, goal, connected=False)
    # "wall-a" holds the pair separator itself; links are not obstacles
    assert found.blocking_obstacles({"wall-a", "base", "cube"}) == ["wall-a", "base"]
    probed = replace(
        found, probes=(ObstacleProbe("wall-a", True, 0.1), ObstacleProbe("base", False, 0.5))
    )
    text = probed.message()
    assert "without wall-a a constrained path exists" in text
    assert "wall-a separates start and goal" in text
    assert "without base still no path" in text


def test_a_probe_plans_the_problem_without_the_obstacle(glass):
    spec, _ = glass
    settings = plan_settings(spec)
    # a budget no loaded machine reaches: the probe's verdict, not its speed, is tested
    settings = replace(
        settings, constrained=replace(settings.constrained, separation_probe_time=120.0)
    )
    probe = _probe(spec.problem, settings, "bottle")
    assert probe.obstacle == "bottle" and probe.solved and probe.seconds > 0.0
