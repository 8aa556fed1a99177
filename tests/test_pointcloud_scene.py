"""The bundled point-cloud scene: one obstacle, a camera cloud; the self filter frees the start.

scenes/panda_shelf_pointcloud.yaml is written by scripts/make_pointcloud_scene.py: a
simulated depth camera that also sees the arm, so the start is free only after the
scene's self filter has removed the arm's voxels.
"""

from __future__ import annotations

import os

import pytest
import yaml

from planner.collision import make_checker
from planner.errors import StateInCollision
from planner.io.scene import load_scene
from planner.planning.pipeline import check_state
from planner.world.shapes import Octree
from tests.conftest import SCENES, bounded

SCENE = os.path.join(SCENES, "panda_shelf_pointcloud.yaml")


@pytest.fixture(scope="module")
def spec():
    return load_scene(SCENE)


def test_the_only_obstacle_is_the_camera_cloud(spec):
    (obstacle,) = spec.world.obstacles
    assert obstacle.name == "camera_cloud"
    assert isinstance(obstacle.shape, Octree)
    assert len(obstacle.shape.centres) > 1000
    assert obstacle.shape.resolution == pytest.approx(0.02)


def test_start_and_goal_are_free_after_the_self_filter(spec):
    checker = make_checker(spec.robot, spec.world)
    for what, q in (("start", spec.problem.start), ("goal", spec.problem.goal.q)):
        check_state(spec.problem, checker, q, what)  # raises if in collision


def test_without_the_self_filter_the_camera_sees_the_arm(tmp_path):
    with open(SCENE, encoding="utf-8") as f:
        doc = yaml.safe_load(f)
    cloud = doc["obstacles"][0]["pointcloud"]
    cloud["path"] = os.path.join(SCENES, cloud["path"])
    cloud["self_filter"] = False
    path = tmp_path / "unfiltered.yaml"
    path.write_text(yaml.safe_dump(doc))
    unfiltered = load_scene(path)
    checker = make_checker(unfiltered.robot, unfiltered.world)
    with pytest.raises(StateInCollision, match="start is in collision") as e:
        check_state(unfiltered.problem, checker, unfiltered.problem.start, "start")
    links = {a for a, _ in e.value.pairs}
    assert {"panda_link4", "panda_link5"} <= links  # the arm the camera sees
    assert all(b == "camera_cloud" for _, b in e.value.pairs)


def test_a_plan_in_the_cloud_clears_the_shapes_the_camera_saw(spec):
    """Re-checked against the source scene's primitives, the sensed world's path is free."""
    from planner.planning import plan
    from planner.planning.verify import recheck_path

    truth = load_scene(os.path.join(SCENES, "panda_shelf.yaml"))
    r = plan(spec.problem, bounded(seed=0))
    assert r.solved, r.message
    check = recheck_path(spec.robot, truth.world, r.path, step=0.005)
    assert check.valid, check.pairs
