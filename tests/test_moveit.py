"""MoveIt PlanningScene / MotionPlanRequest import."""

from __future__ import annotations

import glob
import os

import numpy as np
import pytest

from planner.errors import SceneFileError
from planner.io.moveit import read_motion_plan_request, read_planning_scene
from planner.world.shapes import Box, Cylinder
from tests.conftest import MBM, needs_mbm


@needs_mbm
def test_every_mbm_problem_reads(mbm_suite):
    scenes = sorted(glob.glob(os.path.join(MBM, "problems", "*", "scene*.yaml")))
    assert len(scenes) == 700
    for path in scenes[::7]:
        scene = read_planning_scene(path)
        request = read_motion_plan_request(path.replace("scene0", "request0"))
        assert scene.world.obstacles and request.group == "panda_arm"
        assert len(request.joint_goals) == 1 and len(request.joint_goals[0]) == 7


@needs_mbm
def test_mbm_box_scene_geometry_and_acm():
    scene = read_planning_scene(os.path.join(MBM, "problems", "box_panda", "scene0001.yaml"))
    names = [o.name for o in scene.world.obstacles]
    assert names[:2] == ["Can1", "base"]
    can = scene.world.obstacle("Can1")
    assert isinstance(can.shape, Cylinder) and can.shape.length == pytest.approx(0.14)
    assert can.shape.radius == pytest.approx(0.03)
    base = scene.world.obstacle("base")
    assert isinstance(base.shape, Box) and base.shape.size == (0.7, 0.7, 0.04)
    assert np.allclose(
        base.pose[:3, 3], [0.5699634262116842, 0.1630262043531711, -0.4862264457751538]
    )
    assert scene.world.is_allowed("panda_hand", "panda_leftfinger")
    assert scene.world.is_allowed("panda_link0", "panda_link1")
    assert not scene.world.is_allowed("panda_link0", "panda_hand")  # false in this ACM


@needs_mbm
def test_mbm_problem_start_and_goal(mbm_suite):
    p = mbm_suite.problem("box_panda", 1)
    assert np.allclose(p.start, [0, -0.785, 0, -2.356, 0, 1.571, 0.785])
    assert p.goal.q[1] == pytest.approx(1.7628)


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_object_pose_composes_with_primitive_poses(tmp_path):
    path = _write(
        tmp_path,
        "scene.yaml",
        """
world:
  collision_objects:
    - id: shelf
      pose: {position: [1, 0, 0], orientation: [0, 0, 0.7071068, 0.7071068]}
      primitives: [{type: box, dimensions: [0.1, 0.2, 0.3]}, {type: sphere, dimensions: [0.05]}]
      primitive_poses:
        - {position: [0.5, 0, 0], orientation: [0, 0, 0, 1]}
        - {position: [0, 0, 1], orientation: [0, 0, 0, 1]}
""",
    )
    world = read_planning_scene(path).world
    assert [o.name for o in world.obstacles] == ["shelf/0", "shelf/1"]
    assert np.allclose(world.obstacles[0].pose[:3, 3], [1, 0.5, 0], atol=1e-6)  # rotated by 90 deg


def test_bad_files_are_named(tmp_path):
    with pytest.raises(SceneFileError, match="malformed YAML"):
        read_planning_scene(_write(tmp_path, "a.yaml", "world: [unclosed"))
    with pytest.raises(SceneFileError, match="unknown key .colision_objects"):
        read_planning_scene(_write(tmp_path, "b.yaml", "world: {colision_objects: []}"))
    with pytest.raises(SceneFileError, match="needs 3 dimensions"):
        read_planning_scene(
            _write(
                tmp_path,
                "c.yaml",
                """
world:
  collision_objects: [{id: x, primitives: [{type: box, dimensions: [1, 2]}], primitive_poses: [{}]}]
""",
            )
        )
    with pytest.raises(SceneFileError, match="no joint, position or orientation"):
        read_motion_plan_request(
            _write(tmp_path, "d.yaml", "group_name: arm\ngoal_constraints: []")
        )
    with pytest.raises(SceneFileError, match="file not found"):
        read_motion_plan_request(str(tmp_path / "missing.yaml"))
