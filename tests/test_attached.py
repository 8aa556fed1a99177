"""Attached (grasped) bodies and padding: checked like links, by every backend and level alike."""

from __future__ import annotations

import os

import numpy as np
import pytest
import yaml

from planner.collision import body_pairs, make_checker
from planner.collision.attached import attach
from planner.collision.padding import geometry_report, pad
from planner.errors import InvalidValue, SceneFileError, StateInCollision
from planner.io.scene import load_scene
from planner.kinematics.kinematics import Kinematics
from planner.planning import plan
from planner.planning.problem import JointGoal, Problem
from planner.planning.settings import PlanSettings
from planner.planning.verify import recheck_path
from planner.world import AttachedBody, Box, CollisionPadding, Cylinder, Obstacle, World
from tests.conftest import SCENES, bounded

GLASS = os.path.join(SCENES, "panda_glass_upright.yaml")
CARRY = os.path.join(SCENES, "panda_box_carry.yaml")


def _scene_without(path: str, tmp_path, key: str = "attached", **changes) -> str:
    """A copy of a bundled scene without `key` (and with `changes`), written to tmp_path."""
    with open(path) as f:
        d = yaml.safe_load(f)
    d.pop(key, None)
    d.update(changes)
    out = tmp_path / os.path.basename(path)
    out.write_text(yaml.safe_dump(d))
    return str(out)


@pytest.fixture(scope="module")
def carry():
    return load_scene(CARRY).problem


def test_attached_body_is_robot_geometry_with_its_pairs(carry):
    robot = carry.robot
    (gi,) = robot.attached_geometry
    assert robot.geometry_link(gi) == "carried_box"
    pairs = {frozenset(p.names) for p in body_pairs(robot, carry.world)}
    box_pairs = {n for p in pairs if "carried_box" in p for n in p if n != "carried_box"}
    # every obstacle and every link but its own and its touch links
    assert {o.name for o in carry.world.obstacles} <= box_pairs
    assert {"panda_link7", "panda_link5", "panda_link0"} <= box_pairs
    assert not box_pairs & {"panda_hand", "panda_leftfinger", "panda_rightfinger"}


def test_attached_body_moves_with_its_link(carry):
    robot = carry.robot
    kin = Kinematics(robot)
    body = robot.attached[0]
    for q in (carry.start, carry.goal.q):
        T_hand = kin.frame_pose(q, robot.frame_id("panda_hand"))
        T_box = kin.frame_pose(q, robot.frame_id("carried_box"))
        np.testing.assert_allclose(T_box, T_hand @ body.pose, atol=1e-12)


def test_backends_and_hierarchy_agree_with_attached_and_padding(carry, rng):
    robot = pad(carry.robot, CollisionPadding(0.004, {"panda_link4": 0.02, "carried_box": 0.01}))
    checkers = [
        make_checker(robot, carry.world),
        make_checker(robot, carry.world, "python-fcl"),
        make_checker(robot, carry.world, hierarchy=True),
    ]
    box_hits = 0
    for _ in range(300):
        q = rng.uniform(robot.space.lower, robot.space.upper)
        verdicts = [c.is_valid(q) for c in checkers]
        assert len(set(verdicts)) == 1, (q, verdicts)
        box_hits += any("carried_box" in p for p in checkers[0].colliding_pairs(q))
    assert box_hits > 0  # the body does take part


def test_padding_grows_links_and_bodies(carry, rng):
    robot = carry.robot
    # the table touches the base 1 mm below it: a padding of more would always collide
    world = World(tuple(o for o in carry.world.obstacles if o.name != "table"))
    checker = make_checker(robot, world)
    states = (rng.uniform(robot.space.lower, robot.space.upper) for _ in range(500))
    q = next(q for q in states if 0.01 < checker.clearance(q) < 0.05)
    d = checker.clearance(q)
    padded = pad(robot, CollisionPadding(d + 0.002))
    assert not make_checker(padded, world).is_valid(q)
    assert not make_checker(padded, world, "python-fcl").is_valid(q)
    assert not make_checker(padded, world, hierarchy=True).is_valid(q)
    # a self pair grows by twice the padding
    assert make_checker(pad(robot, CollisionPadding(d / 2 - 0.002)), world).is_valid(q)
    report = geometry_report(padded)
    assert report["padding"] == pytest.approx(d + 0.002)
    assert report["attached"][0]["name"] == "carried_box"


def test_box_carry_path_is_verified_with_the_box(carry):
    r = plan(carry, bounded(seed=0))
    assert r.solved, r.message
    check = recheck_path(carry.robot, carry.world, r.path, step=0.005, backend="python-fcl")
    assert check.valid, check.pairs


def test_path_planned_without_the_box_collides_with_it_attached(carry, tmp_path):
    bare = load_scene(_scene_without(CARRY, tmp_path)).problem
    assert not bare.robot.attached
    r = plan(bare, bounded(seed=0))
    assert r.solved, r.message
    assert recheck_path(bare.robot, bare.world, r.path, step=0.005).valid
    check = recheck_path(carry.robot, carry.world, r.path, step=0.005)
    assert not check.valid
    assert any("carried_box" in p for p in check.pairs)


def test_glass_upright_carries_its_glass():
    problem = load_scene(GLASS).problem
    assert [b.name for b in problem.robot.attached] == ["glass"]
    assert isinstance(problem.robot.attached[0].shape, Cylinder)


@pytest.mark.parametrize(
    "change, words",
    [
        ({"link": "panda_hnd"}, ["attached body 'carried_box'", "panda_hnd"]),
        ({"touch_links": ["panda_leftfingr"]}, ["touch link", "panda_leftfingr"]),
    ],
)
def test_unknown_link_or_touch_link_is_one_line(tmp_path, change, words):
    with open(CARRY) as f:
        d = yaml.safe_load(f)
    d["attached"][0].update(change)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(d))
    with pytest.raises(SceneFileError) as e:
        load_scene(str(path))
    msg = str(e.value)
    assert "\n" not in msg and all(w in msg for w in words), msg


def test_attached_body_in_collision_at_the_start_names_the_pair(tmp_path):
    with open(CARRY) as f:
        d = yaml.safe_load(f)
    d["attached"][0]["box"] = [0.05, 0.05, 0.6]  # reaches through the shelf's side
    path = tmp_path / "long.yaml"
    path.write_text(yaml.safe_dump(d))
    problem = load_scene(str(path)).problem
    with pytest.raises(StateInCollision) as e:
        plan(problem, PlanSettings(seed=0))
    assert "start is in collision" in str(e.value) and "carried_box <-> " in str(e.value)


def test_attach_refuses_taken_and_repeated_names(panda):
    box = Box((0.04, 0.04, 0.12))
    with pytest.raises(InvalidValue, match="taken"):
        attach(panda, [AttachedBody("panda_link3", "panda_hand", box)])
    with pytest.raises(InvalidValue, match="repeated"):
        attach(panda, [AttachedBody("b", "panda_hand", box), AttachedBody("b", "panda_link7", box)])


def test_attached_robot_plans_in_a_world_of_its_own(panda):
    """The derived robot is a robot like any other: a joint goal in open space is reached."""
    T = np.eye(4)
    T[2, 3] = 0.115
    fingers = ("panda_leftfinger", "panda_rightfinger")
    robot = attach(panda, [AttachedBody("b", "panda_hand", Box((0.04, 0.04, 0.12)), T, fingers)])
    floor = np.eye(4)
    floor[2, 3] = -0.011
    world = World((Obstacle("floor", Box((2, 2, 0.02)), floor),))
    q0 = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
    q1 = np.array([1.0, 0.2, 0.3, -1.8, 0.2, 2.2, 0.3])
    problem = Problem(robot, world, q0, JointGoal(q1), name="open")
    r = plan(problem, bounded(seed=1))
    assert r.solved, r.message
    assert recheck_path(robot, world, r.path, step=0.005).valid
