"""Input files read strictly and boundedly: duplicate keys, aliases, sizes, types, quoted values.

One test per kind of bad file content (bad command lines are in
tests/test_inputs_cli.py).
"""

from __future__ import annotations

import os
import textwrap

import numpy as np
import pytest

from planner.errors import (
    DuplicateKey,
    GroupNotFound,
    InputError,
    InvalidValue,
    JointLimitViolation,
    SceneFileError,
    quote,
)
from planner.io import yamlio
from planner.io.moveit import read_motion_plan_request, read_planning_scene, robot_for_request
from planner.io.scene import MAX_OBSTACLES, load_scene
from planner.io.yamlio import MAX_FILE_BYTES, load_yaml
from tests.conftest import MBM, needs_mbm

BASE = """\
robot: {name: panda}
obstacles:
  - {name: table, box: [1, 1, 0.04], pose: {xyz: [0.4, 0, -0.03]}}
start: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
goal: [0.5, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
"""


def _write(tmp_path, text: str | bytes, name: str = "scene.yaml") -> str:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return str(path)


def test_a_key_given_twice_is_refused_with_both_lines(tmp_path):
    path = _write(tmp_path, BASE + "start: [0.1, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]\n")
    with pytest.raises(DuplicateKey) as e:
        load_scene(path)
    assert (e.value.key, e.value.first_line, e.value.line) == ("start", 4, 6)
    assert str(e.value) == f"{path}: key 'start' given twice (lines 4 and 6): keep one"


def test_a_nested_key_given_twice_is_refused_too(tmp_path):
    path = _write(tmp_path, BASE.replace("box: [1, 1, 0.04]", "box: [1, 1, 0.04], box: [2, 2, 2]"))
    with pytest.raises(DuplicateKey, match="key 'box' given twice"):
        load_scene(path)


def test_merge_keys_may_still_be_overridden(tmp_path):
    d = load_yaml(_write(tmp_path, "base: &b {x: 1, y: 2}\nother: {<<: *b, y: 3}\n"))
    assert d["other"] == {"x": 1, "y": 3}


def test_an_alias_bomb_is_refused_with_a_short_message(tmp_path):
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 9)]
    text = "\n".join(lines) + "\n" + BASE.replace("start: [", "startx: [") + "start: *a8\n"
    assert len(text) < 2000  # expands to 9**9 = 387 million values
    with pytest.raises(SceneFileError, match="expands to more than 1,000,000 values") as e:
        load_scene(_write(tmp_path, text))
    assert len(str(e.value)) < 300


def test_a_recursive_alias_and_deep_nesting_are_refused(tmp_path):
    with pytest.raises(SceneFileError, match="recursive alias at line 1"):
        load_yaml(_write(tmp_path, "a: &a [1, *a]\n", "r.yaml"))
    with pytest.raises(SceneFileError, match="nested more than 100 levels"):
        load_yaml(_write(tmp_path, "a: " + "[" * 500 + "]" * 500 + "\n", "d.yaml"))


def test_an_alias_within_bounds_is_read(tmp_path):
    text = BASE.replace("start: [", "start: &s [") + "goalx: 1\n"
    text = text.replace("goal: [0.5, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]", "goal: *s")
    with pytest.raises(SceneFileError, match="unknown key 'goalx'"):  # read, then checked
        load_scene(_write(tmp_path, text))


def test_a_file_larger_than_the_bound_is_refused_before_parsing(tmp_path):
    path = _write(tmp_path, BASE + "# " + "x" * MAX_FILE_BYTES + "\n")
    with pytest.raises(SceneFileError, match="larger than 2 MB: refused"):
        load_scene(path)


def test_more_obstacles_than_the_bound_are_refused(tmp_path):
    boxes = "".join(
        f"  - {{name: b{i}, box: [0.01, 0.01, 0.01], pose: {{xyz: [2, {i * 0.02}, 0]}}}}\n"
        for i in range(MAX_OBSTACLES + 1)
    )
    text = BASE.replace("obstacles:\n", "obstacles:\n" + boxes)
    with pytest.raises(SceneFileError, match=f"{MAX_OBSTACLES + 2} obstacles, more than 2000"):
        load_scene(_write(tmp_path, text))


def test_an_unreadable_file_is_named(tmp_path, monkeypatch):
    path = _write(tmp_path, BASE)

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(yamlio, "open", refuse, raising=False)  # root reads any mode bits
    with pytest.raises(SceneFileError, match=r"scene.yaml: cannot be read \(Permission denied\)"):
        load_scene(path)


@pytest.mark.parametrize(
    "data, message",
    [
        (b"robot: {name: panda\n", "malformed YAML at line 2, column 1"),
        (b"\x00\x01\x02binary", "malformed YAML"),
        (b"\xff\xfe\xfa", "not a UTF-8 text file"),
        (b"a: " + b"9" * 5000 + b"\n", "cannot read a value"),
        (b"a: 2001-13-45\n", "unknown key 'a'"),  # a string, not a date that cannot be
        (b"", "empty file"),
        (b"- 1\n- 2\n", "top level must be a mapping, got list"),
    ],
)
def test_malformed_files_give_one_line(tmp_path, data, message):
    with pytest.raises(SceneFileError, match=message) as e:
        load_scene(_write(tmp_path, data))
    assert "\n" not in str(e.value)


@pytest.mark.parametrize(
    "edit, message",
    [
        (("obstacles:", "description: [a, b]\nobstacles:"), "description: expected a string"),
        (("obstacles:", "description: 12\nobstacles:"), "description: expected a string"),
        (("robot: {name: panda}", "robot: {name: panda, urdf: arm.urdf}"), "give one"),
        (("robot: {name: panda}", "robot: {name: [panda]}"), "robot.name: expected a name"),
        (("obstacles:", "planner: {time_limit: ten}\nobstacles:"), "time_limit: expected a"),
        (("obstacles:", "planner: {seed: 99999999999999999999}\nobstacles:"), "2\\*\\*63 - 1"),
        (("obstacles:", "planner: {planning_step: 1.0e-300}\nobstacles:"), "at least 0.001 m"),
        (("obstacles:", "planner: {name: [RRT]}\nobstacles:"), "planner: expected a planner name"),
        (("obstacles:", "planner: [1]\nobstacles:"), "planner: expected a mapping"),
        (("obstacles:\n", "obstacles: {a: 1}\n#"), "obstacles: expected a list"),
        (("box: [1, 1, 0.04]", "box: [1, 1, 1.0e+400]"), "non-finite"),
        (("box: [1, 1, 0.04]", "box: [1, 1, 1" + "0" * 400 + "]"), "box: non-finite"),
        (
            ("start: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]", "start: {panda_joint1: ten}"),
            "start.panda_joint1: expected a finite number, got 'ten'",
        ),
    ],
)
def test_bad_values_name_the_file_and_key(tmp_path, edit, message):
    text = BASE.replace(*edit, 1)
    assert text != BASE
    path = _write(tmp_path, text)
    with pytest.raises(InputError, match=message) as e:
        load_scene(path)
    assert path in str(e.value)


def test_a_huge_quoted_value_is_cut(tmp_path):
    path = _write(
        tmp_path, BASE.replace("obstacles:", f"description: [{'x' * 100_000}]\nobstacles:")
    )
    with pytest.raises(SceneFileError) as e:
        load_scene(path)
    assert len(str(e.value)) < len(path) + 300


def test_quote_prints_numpy_values_as_numbers_and_bounds_its_work():
    assert quote(np.float64(-0.12)) == "-0.12"
    assert quote([np.float64(1.5), np.int64(3)]) == "[1.5, 3]"
    assert quote(np.arange(3)) == "[0, 1, 2]"
    assert quote(10**5000) == "<integer of about 5001 digits>"
    nested: list = ["lol"]
    for _ in range(30):
        nested = [nested] * 9  # 9**30 values: printed without being walked
    assert len(quote(nested)) < 250
    assert len(quote("y" * 10_000)) < 250


def test_a_limit_violation_prints_every_digit_and_no_numpy_repr(panda):
    q = panda.space.neutral().copy()
    q[0] = np.float64(panda.space.upper[0] + 0.01)
    with pytest.raises(JointLimitViolation) as e:
        panda.space.check_configuration(q, "start")
    text = str(e.value)
    assert (
        "np." not in text
        and repr(float(panda.space.upper[0])) in text
        and repr(float(q[0])) in text
    )


@needs_mbm
def test_a_group_without_an_srdf_says_that_groups_come_from_one(tmp_path):
    request = read_motion_plan_request(
        os.path.join(MBM, "problems", "box_panda", "request0001.yaml")
    )
    with pytest.raises(InvalidValue, match="'panda_arm' needs an SRDF .*give --srdf"):
        robot_for_request(request, os.path.join(MBM, "panda.urdf"), None)


@needs_mbm
def test_a_urdf_given_as_the_srdf_is_named(tmp_path):
    request = read_motion_plan_request(
        os.path.join(MBM, "problems", "box_panda", "request0001.yaml")
    )
    urdf = os.path.join(MBM, "panda.urdf")
    with pytest.raises(SceneFileError, match="panda.urdf: defines no planning group .*SRDF"):
        robot_for_request(request, urdf, urdf)


def test_an_empty_group_list_says_where_groups_come_from():
    assert "groups come from an SRDF" in str(GroupNotFound("panda_arm", []))


def test_moveit_messages_check_types(tmp_path):
    scene = """\
        world:
          collision_objects:
            - id: box
              primitives: [{type: box, dimensions: [0.1, .nan, 0.1]}]
              primitive_poses: [{position: [0, 0, 0], orientation: [0, 0, 0, 1]}]
        """
    with pytest.raises(SceneFileError, match=r"primitives\[0\].dimensions: non-finite"):
        read_planning_scene(_write(tmp_path, textwrap.dedent(scene), "s.yaml"))
    state = "robot_state: {joint_state: {name: [a, b], position: [0.1]}}\n"
    with pytest.raises(SceneFileError, match="2 names but 1 positions"):
        read_planning_scene(_write(tmp_path, state, "s2.yaml"))
    request = "allowed_planning_time: {a: 1}\ngoal_constraints: [{joint_constraints: "
    request += "[{joint_name: j, position: 0}]}]\n"
    with pytest.raises(SceneFileError, match="allowed_planning_time: expected a finite number"):
        read_motion_plan_request(_write(tmp_path, request, "r.yaml"))
