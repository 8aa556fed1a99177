"""Self pairs proven never to collide over their one joint: proofs checked densely."""

from __future__ import annotations

import numpy as np
import pytest

from planner.collision import body_pairs, make_checker
from planner.collision.apart_pairs import never_in_contact
from planner.model.robot import Robot
from planner.world.world import World

# a post on the base; an arm on joint j sweeps around it at the post's height. The SRDF
# (empty) keeps the adjacent pair: without one, bodies joined by a joint are not checked
ARM = """<robot name="sweeper">
  <link name="base">
    <collision>
      <origin xyz="{post} 0 0.1"/><geometry><box size="0.04 0.04 0.2"/></geometry>
    </collision>
  </link>
  <link name="arm">
    <collision><origin xyz="0.2 0 0"/><geometry><box size="0.4 0.04 0.04"/></geometry></collision>
  </link>
  <joint name="j" type="revolute">
    <parent link="base"/><child link="arm"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
</robot>
"""


def _sweeper(tmp_path, post: float) -> Robot:
    path = tmp_path / f"sweeper_{post}.urdf"
    path.write_text(ARM.format(post=post))
    srdf = tmp_path / "sweeper.srdf"
    srdf.write_text('<robot name="sweeper"/>')
    return Robot(str(path), str(srdf))


def _pair(robot):
    pairs = body_pairs(robot, World(()), drop_apart=False)
    assert [p.names for p in pairs] == [("base", "arm")]
    return pairs


def _dense_contacts(robot, n: int) -> int:
    """States of j2 (n over its range) at which python-fcl finds base and arm in contact."""
    fcl = make_checker(robot, World(()), "python-fcl")  # every pair, none dropped
    return sum(not fcl.is_valid(np.array([t])) for t in np.linspace(-3, 3, n))


def test_an_arm_that_reaches_the_post_is_kept(tmp_path):
    robot = _sweeper(tmp_path, post=0.3)
    pairs = _pair(robot)
    assert never_in_contact(robot, pairs) == frozenset()
    assert [p.names for p in body_pairs(robot, World(()))] == [("base", "arm")]
    assert _dense_contacts(robot, 601) > 0  # the pair does collide


def test_an_arm_that_cannot_reach_the_post_is_proven_apart(tmp_path):
    robot = _sweeper(tmp_path, post=0.6)
    pairs = _pair(robot)
    assert never_in_contact(robot, pairs) == frozenset({(pairs[0].a, pairs[0].b)})
    assert body_pairs(robot, World(())) == []  # dropped from the checked pairs
    assert _dense_contacts(robot, 6001) == 0  # and no state of the range collides


@pytest.mark.parametrize("name", ["ur5", "baxter"])
def test_proven_pairs_stay_apart_at_random_states(name, rng):
    """Every proven pair of an example-robot-data arm, at 300 random states, by python-fcl."""
    robot = Robot.from_name(name)
    pairs = body_pairs(robot, World(()), drop_apart=False)
    proven = never_in_contact(robot, pairs)
    assert proven  # the UR5's wrist 2 and flange; Baxter's arm against the other shoulder
    fcl = make_checker(robot, World(()), "python-fcl")
    names = {p.names for p in pairs if (p.a, p.b) in proven}
    for _ in range(300):
        q = robot.space.random_configuration(rng)
        assert not names & set(fcl.colliding_pairs(q))
