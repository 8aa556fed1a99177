"""MoveIt's attached collision objects, link padding and scale, and binary octomaps."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import yaml

from planner.cli import main
from planner.errors import SceneFileError
from planner.io.moveit import read_motion_plan_request, read_planning_scene
from planner.io.moveit.problem import problem_from_moveit, robot_for_request
from planner.kinematics.kinematics import Kinematics
from planner.planning.verify import recheck_path
from planner.world.octomap import encode_binary, voxel_centres
from planner.world.shapes import Box, Octree
from tests.conftest import BOUNDED_ARGS, MBM, needs_mbm

FOLDER = os.path.join(MBM, "problems", "box_panda")

HELD_BOX = {
    "link_name": "panda_hand",
    "object": {
        "id": "held_box",
        "header": {"frame_id": "panda_hand"},
        "pose": {"position": [0, 0, 0.1034], "orientation": [0, 0, 0, 1]},
        "primitives": [{"type": "box", "dimensions": [0.04, 0.04, 0.12]}],
        "primitive_poses": [{"position": [0, 0, 0.01], "orientation": [0, 0, 0, 1]}],
        "operation": 0,
        "subframe_names": [],
        "subframe_poses": [],
    },
    "touch_links": ["panda_hand", "panda_leftfinger", "panda_rightfinger"],
    "detach_posture": {"joint_names": [], "points": []},
    "weight": 0.2,
}


def _write(tmp_path, name, data) -> str:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return str(path)


def test_attached_objects_padding_and_scale_are_read(tmp_path):
    scene = {
        "robot_state": {"attached_collision_objects": [HELD_BOX]},
        "link_padding": [
            {"link_name": "panda_link5", "padding": 0.01},
            {"link_name": "panda_link1", "padding": 0.0},
        ],
        "link_scale": [{"link_name": "panda_link6", "scale": 1.1}],
        "world": {"collision_objects": []},
    }
    read = read_planning_scene(_write(tmp_path, "scene.yaml", scene))
    (a,) = read.attached
    assert a.link == "panda_hand" and a.frame == "panda_hand"
    (body,) = a.bodies
    assert isinstance(body.shape, Box) and body.shape.size == (0.04, 0.04, 0.12)
    np.testing.assert_allclose(body.pose[:3, 3], [0, 0, 0.1134])
    assert body.touch_links == ("panda_hand", "panda_leftfinger", "panda_rightfinger")
    assert dict(read.padding.links) == {"panda_link5": 0.01}  # zeros are MoveIt's defaults
    assert dict(read.padding.scale) == {"panda_link6": 1.1}


def test_bad_attached_operation_and_padding_are_named(tmp_path):
    bad = {**HELD_BOX, "object": {**HELD_BOX["object"], "operation": 7}}
    with pytest.raises(SceneFileError, match="operation"):
        read_planning_scene(
            _write(tmp_path, "a.yaml", {"robot_state": {"attached_collision_objects": [bad]}})
        )
    with pytest.raises(SceneFileError, match="padding of 'panda_link5'"):
        read_planning_scene(
            _write(
                tmp_path, "b.yaml", {"link_padding": [{"link_name": "panda_link5", "padding": -1}]}
            )
        )


def test_binary_octomap_is_an_octree_obstacle(tmp_path, rng):
    res = 0.05
    centres = voxel_centres(rng.uniform(0.3, 0.6, size=(200, 3)), res)
    data = np.frombuffer(encode_binary(centres, res), dtype=np.int8).tolist()
    scene = {
        "world": {
            "octomap": {
                "header": {"frame_id": "world"},
                "origin": {"position": [0, 0, 0.5], "orientation": [0, 0, 0, 1]},
                "octomap": {"binary": True, "id": "OcTree", "resolution": res, "data": data},
            }
        }
    }
    (o,) = read_planning_scene(_write(tmp_path, "octo.yaml", scene)).world.obstacles
    assert isinstance(o.shape, Octree) and len(o.shape.centres) == len(centres)
    assert o.pose[2, 3] == pytest.approx(0.5)
    scene["world"]["octomap"]["octomap"]["binary"] = False
    with pytest.raises(SceneFileError, match="only binary octomaps"):
        read_planning_scene(_write(tmp_path, "text.yaml", scene))


def _mbm_with_box(tmp_path, where: str) -> tuple[str, str]:
    """An MBM problem with the held box attached in the scene or in the request's start.

    MBM's goal grasps the can: the box is placed where the can stood, so the can goes.
    """
    with open(os.path.join(FOLDER, "scene0001.yaml")) as f:
        scene = yaml.safe_load(f)
    objects = scene["world"]["collision_objects"]
    scene["world"]["collision_objects"] = [o for o in objects if o["id"] != "Can1"]
    with open(os.path.join(FOLDER, "request0001.yaml")) as f:
        request = yaml.safe_load(f)
    target = scene["robot_state"] if where == "scene" else request["start_state"]
    target["attached_collision_objects"] = [HELD_BOX]
    return _write(tmp_path, "scene.yaml", scene), _write(tmp_path, "request.yaml", request)


@needs_mbm
@pytest.mark.parametrize("where", ["scene", "request"])
def test_mbm_problem_with_an_attached_box(tmp_path, where):
    scene_path, request_path = _mbm_with_box(tmp_path, where)
    request = read_motion_plan_request(request_path)
    robot = robot_for_request(
        request, os.path.join(MBM, "panda.urdf"), os.path.join(MBM, "panda.srdf")
    )
    problem = problem_from_moveit(robot, read_planning_scene(scene_path), request)
    assert [b.name for b in problem.robot.attached] == ["held_box"]
    kin = Kinematics(problem.robot)
    T_hand = kin.frame_pose(problem.start, problem.robot.frame_id("panda_hand"))
    T_box = kin.frame_pose(problem.start, problem.robot.frame_id("held_box"))
    np.testing.assert_allclose(np.linalg.inv(T_hand) @ T_box[:, 3], [0, 0, 0.1134, 1], atol=1e-9)


@needs_mbm
def test_cli_plans_with_the_attached_box_and_reports_it(tmp_path):
    scene_path, request_path = _mbm_with_box(tmp_path, "scene")
    out = tmp_path / "r.json"
    args = ["plan", "--urdf", os.path.join(MBM, "panda.urdf")]
    args += ["--srdf", os.path.join(MBM, "panda.srdf"), "--moveit-scene", scene_path]
    args += ["--moveit-request", request_path, *BOUNDED_ARGS, "--json", str(out)]
    assert main(args) == 0
    d = json.loads(out.read_text())
    assert d["collision"]["attached"][0]["name"] == "held_box"
    request = read_motion_plan_request(request_path)
    robot = robot_for_request(
        request, os.path.join(MBM, "panda.urdf"), os.path.join(MBM, "panda.srdf")
    )
    problem = problem_from_moveit(robot, read_planning_scene(scene_path), request)
    check = recheck_path(problem.robot, problem.world, np.array(d["path"]), step=0.005)
    assert check.valid, check.pairs


def test_inline_meshes_of_world_and_attached_objects(tmp_path, panda, rng):
    """A shape_msgs/Mesh cube: read, checked by both backends alike, and the same as a box."""
    from planner.collision import make_checker
    from planner.collision.attached import attach
    from planner.io.moveit.problem import attached_bodies
    from planner.world import World

    corners = [[x, y, z] for x in (-0.05, 0.05) for y in (-0.05, 0.05) for z in (-0.05, 0.05)]
    faces = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1]]
    faces += [[2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]
    mesh = {
        "vertices": [{"x": x, "y": y, "z": z} for x, y, z in corners],
        "triangles": [{"vertex_indices": f} for f in faces],
    }
    cube = {"id": "cube", "meshes": [mesh], "mesh_poses": [{"position": [0.45, 0.0, 0.45]}]}
    held = {
        "link_name": "panda_hand",
        "object": {"id": "held", "meshes": [mesh], "mesh_poses": [{"position": [0, 0, 0.16]}]},
        "touch_links": ["panda_leftfinger", "panda_rightfinger"],
    }
    scene = {
        "world": {"collision_objects": [cube]},
        "robot_state": {"attached_collision_objects": [held]},
    }
    read = read_planning_scene(_write(tmp_path, "mesh.yaml", scene))
    (o,) = read.world.obstacles
    assert o.shape.inline and o.shape.triangles.shape == (12, 3)
    q0 = panda.space.neutral()
    robot = attach(panda, [b for a in read.attached for b in attached_bodies(panda, a, q0)])
    as_box = World((o.__class__(o.name, Box((0.1, 0.1, 0.1)), o.pose),))
    checkers = [make_checker(robot, read.world), make_checker(robot, read.world, "python-fcl")]
    truth = make_checker(robot, as_box)
    hits = 0
    for _ in range(200):
        q = rng.uniform(robot.space.lower, robot.space.upper)
        expected = truth.is_valid(q)  # a closed cube's surface: touching it is hitting it
        assert [c.is_valid(q) for c in checkers] == [expected] * 2
        hits += not expected
    assert hits
    bad = {**mesh, "triangles": [{"vertex_indices": [0, 1, 9]}]}
    scene["world"]["collision_objects"] = [{**cube, "meshes": [bad]}]
    with pytest.raises(SceneFileError, match="vertex index"):
        read_planning_scene(_write(tmp_path, "bad.yaml", scene))
