"""A concave link whose convex hull holds an obstacle: the certificate asks the mesh distance.

A fork (a U-shaped mesh) slides on a prismatic joint along a bar that sits between its
prongs, 5 mm from each. The fork's hull contains the bar, so a hull distance bounds
nothing there and only the mesh distance can certify the motion in a few splits (UR5
links hold such pairs: forearm and wrist 2 stay 1-15 mm apart).
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from planner.collision import CertificateRule, make_checker
from planner.model.robot import Robot
from planner.planning.verify import recheck_path
from planner.world.shapes import Box
from planner.world.world import Obstacle, World
from tests.test_hierarchy import _python_certificate

URDF = """<robot name="fork_slider">
  <link name="base"/>
  <link name="fork">
    <collision><geometry><mesh filename="{mesh}"/></geometry></collision>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="base"/><child link="fork"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.2" effort="1" velocity="1"/>
  </joint>
</robot>
"""


@pytest.fixture(scope="module")
def fork(tmp_path_factory):
    d = tmp_path_factory.mktemp("fork")
    parts = [  # prongs along x at y = +-0.05 (inner faces at +-0.04), joined at x = 0
        trimesh.creation.box((0.4, 0.02, 0.1), trimesh.transformations.translation_matrix(t))
        for t in ((0.2, 0.05, 0.0), (0.2, -0.05, 0.0))
    ]
    parts.append(trimesh.creation.box((0.02, 0.12, 0.1)))  # the plate at x = 0
    trimesh.util.concatenate(parts).export(d / "fork.stl")
    (d / "fork.urdf").write_text(URDF.format(mesh=str(d / "fork.stl")))
    robot = Robot(str(d / "fork.urdf"))
    pose = np.eye(4)
    pose[:3, 3] = (0.3, 0.0, 0.0)  # between the prongs, 5 mm from each, 0.27 m from the base plate
    world = World((Obstacle("bar", Box((0.04, 0.07, 0.3)), pose),))
    return robot, world


def test_a_pair_inside_a_hull_is_certified_by_its_mesh_distance(fork):
    robot, world = fork
    checker = make_checker(robot, world, hierarchy=True)
    qa, qb = np.array([0.0]), np.array([0.2])
    assert recheck_path(robot, world, np.vstack([qa, qb]), step=0.001).valid  # truly free
    rule = CertificateRule(exact_margin=0.0)
    verdict = checker.certify_motion(qa, qb, rule, trace=True)
    assert verdict.certified
    # 0.2 m of motion at 5 mm of clearance: tens of states; splitting the hull's bound of
    # zero down to the 0.1 mm tolerance would take thousands
    assert verdict.states < 200
    python = _python_certificate(checker, qa, qb, rule)  # the rule in Python agrees
    assert python.certified
    np.testing.assert_array_equal(verdict.trace_t, python.trace_t)
