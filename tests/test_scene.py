"""The native scene format: bundled scenes and clear errors for bad files."""

from __future__ import annotations

import glob
import os

import numpy as np
import pytest

from planner.collision import make_checker
from planner.errors import SceneFileError
from planner.io.scene import load_scene, plan_settings
from tests.conftest import SCENES


@pytest.mark.parametrize("path", sorted(glob.glob(os.path.join(SCENES, "*.yaml"))))
def test_bundled_scenes_have_valid_start_and_goal(path):
    spec = load_scene(path)
    chk = make_checker(spec.robot, spec.world)
    assert spec.robot.dof >= 7
    assert chk.is_valid(spec.problem.start), chk.colliding_pairs(spec.problem.start)
    if hasattr(spec.problem.goal, "q"):
        assert chk.is_valid(spec.problem.goal.q), chk.colliding_pairs(spec.problem.goal.q)
    assert plan_settings(spec).time_limit > 0


BASE = """
robot: {name: panda}
obstacles:
  - {name: table, box: [1, 1, 0.04], pose: {xyz: [0.4, 0, -0.03]}}
start: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
goal: {panda_joint1: 0.5, panda_joint2: -0.785, panda_joint3: 0.0, panda_joint4: -2.356,
       panda_joint5: 0.0, panda_joint6: 1.571, panda_joint7: 0.785}
"""


def _scene(tmp_path, text):
    path = tmp_path / "scene.yaml"
    path.write_text(text)
    return str(path)


def test_a_minimal_scene_reads(tmp_path):
    spec = load_scene(_scene(tmp_path, BASE))
    assert spec.problem.goal.q[0] == 0.5
    assert spec.world.obstacle("table").pose[2, 3] == pytest.approx(-0.03)


@pytest.mark.parametrize(
    "edit, message",
    [
        (("obstacles:", "obstacle:"), "unknown key 'obstacle' in scene; known keys: .*obstacles"),
        (("box: [1, 1, 0.04]", "box: [1, 1]"), "obstacle 'table'.box: expected 3 numbers"),
        (("box: [1, 1, 0.04]", "box: [1, -1, 0.04]"), "positive number"),
        (
            ("{xyz: [0.4, 0, -0.03]}", "{xyz: [0.4, 0, -0.03], rpy: [0, 0]}"),
            "rpy: expected 3 numbers",
        ),
        (("name: panda}", "name: pandas}"), "unknown robot 'pandas'"),
        (("panda_joint1: 0.5", "elbow: 0.5"), "unknown joint 'elbow'"),
        (("start: [0.0, -0.785,", "start: [0.0, .nan,"), "non-finite"),
        (("start: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]", "start: folded"), "folded"),
        (
            ("box: [1, 1, 0.04]", "mesh: missing.stl"),
            "mesh 'missing.stl' of obstacle 'table' not found",
        ),
        (("start:", "# start:"), "missing key 'start'"),
        (("table, box", "table, sphere: 0.1, box"), "exactly one shape"),
    ],
)
def test_bad_scenes_name_the_problem(tmp_path, edit, message):
    text = BASE.replace(*edit)
    assert text != BASE
    with pytest.raises(Exception, match=message) as info:
        load_scene(_scene(tmp_path, text))
    from planner.errors import InputError

    assert isinstance(info.value, InputError)


def test_malformed_yaml_names_the_file(tmp_path):
    path = _scene(tmp_path, "robot: {name: panda\n")
    with pytest.raises(SceneFileError, match="scene.yaml: malformed YAML"):
        load_scene(path)


def test_allowed_collision_names_are_checked(tmp_path):
    with pytest.raises(Exception, match="unknown name 'tabel'"):
        load_scene(_scene(tmp_path, BASE + "allowed_collisions: [[panda_link0, tabel]]\n"))
    spec = load_scene(_scene(tmp_path, BASE + "allowed_collisions: [[panda_link0, table]]\n"))
    assert spec.world.is_allowed("table", "panda_link0")


def test_named_state_and_planner_block(tmp_path):
    text = BASE.replace("start: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]", "start: default")
    text += "planner: {name: PRM, time_limit: 2, seed: 3, settings: {max_nearest_neighbors: 8}}\n"
    spec = load_scene(_scene(tmp_path, text))
    assert np.isclose(spec.problem.start[3], -2.35619)
    s = plan_settings(spec)
    assert (s.planner, s.time_limit, s.seed) == ("PRM", 2, 3)
    assert s.planner_settings.max_nearest_neighbors == 8
    assert plan_settings(spec, planner="RRTConnect", seed=9).seed == 9
    assert plan_settings(spec, planner="RRTConnect").planner_settings is None  # its defaults


def test_planner_settings_choose_ompl_rrt_connect_and_refuse_a_non_flag(tmp_path):
    rrt = "planner: {name: RRTConnect, settings: {compiled: false, exploration: {tree_ratio: 0}}}"
    spec = load_scene(_scene(tmp_path, BASE + rrt + "\n"))
    ps = plan_settings(spec).planner_settings
    assert ps.compiled is False and ps.exploration.tree_ratio == 0
    bad = "planner: {name: RRTConnect, settings: {compiled: maybe}}\n"
    with pytest.raises(SceneFileError, match="compiled.*expected true or false"):
        load_scene(_scene(tmp_path, BASE + bad))
    with pytest.raises(SceneFileError, match="unknown key 'compiled'"):
        load_scene(_scene(tmp_path, BASE + "planner: {compiled: false}\n"))
