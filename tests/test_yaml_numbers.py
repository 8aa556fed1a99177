"""Numbers in YAML files as other tools write them: YAML 1.2 floats, read by every reader.

PyYAML alone follows YAML 1.1, which reads `5e0`, `1E-3` and `-.5` as strings; MoveIt
(ROS 2's parameter reader) and YAML 1.2 read them as floats, and so does
`planner.io.yamlio`. Each reader is checked on a bundled file whose every float is
rewritten in a form only YAML 1.2 takes (`0.35` as `35E-2`): it must read the same values.
"""

from __future__ import annotations

import io
import math
import os
import re
from decimal import Decimal

import numpy as np
import pytest

from planner.bench.spec import load_spec
from planner.errors import SceneFileError
from planner.io import yamlio
from planner.io.joint_limits import read_joint_limits
from planner.io.moveit import (
    problem_from_moveit,
    read_motion_plan_request,
    read_planning_scene,
    robot_for_request,
)
from planner.io.scene import load_scene, plan_settings
from planner.io.yamlio import dump_yaml, load_yaml, loads_yaml
from tests.conftest import MBM, ROOT, SCENES, needs_mbm


@pytest.mark.parametrize(
    "text, value",
    [
        ("5e0", 5.0),
        ("1E-3", 1e-3),
        (".5", 0.5),
        ("-.5", -0.5),
        ("+1e3", 1000.0),
        ("+.5", 0.5),
        ("1.", 1.0),
        ("1.0e+3", 1000.0),
        ("-1e-05", -1e-05),
        (".inf", math.inf),
        ("-.Inf", -math.inf),
        ("12", 12),
        ("-3", -3),
        ("0x1F", 31),
        ("010", 8),  # leading-zero octal: YAML 1.1 and ROS 2 (strtol, base 0) read 8
    ],
)
def test_numbers(text, value):
    got = loads_yaml(f"v: {text}", "t")["v"]
    assert got == value and type(got) is type(value)


def test_minus_zero_and_nan():
    assert math.copysign(1.0, loads_yaml("v: -0.0", "t")["v"]) == -1.0
    assert math.isnan(loads_yaml("v: .nan", "t")["v"])


@pytest.mark.parametrize(
    "text",
    # digit separators, base 60, binary: neither YAML 1.2 nor MoveIt reads them as numbers;
    # nor are dates dates
    ["1_000", "1_000.5", "1:30", "1:30.5", "0b101", "0o17", "1e", "e5", "2001-12-14", "'5e0'"],
)
def test_strings(text):
    assert isinstance(loads_yaml(f"v: {text}", "t")["v"], str)


def test_a_string_that_looks_like_a_number_is_written_quoted():
    data = {"names": ["5e0", "1E3", "-.5", "1_000", "x"], "v": [1e-05, -0.0, 5.0]}
    out = io.StringIO()
    dump_yaml(data, out)
    assert loads_yaml(out.getvalue(), "t") == data
    assert "'5e0'" in out.getvalue() and "'1E3'" in out.getvalue()


def test_a_value_moveit_would_not_read_as_a_number_is_refused_naming_it(tmp_path):
    path = tmp_path / "joint_limits.yaml"
    path.write_text("joint_limits: {panda_joint1: {max_velocity: 1_000}}\n")
    with pytest.raises(SceneFileError, match="max_velocity.*'1_000'"):
        read_joint_limits(path)


def test_the_library_reads_yaml_only_through_yamlio():
    """Every reader gets the same numbers, limits and errors: no other module calls PyYAML."""
    calls = re.compile(r"\byaml\.(safe_load|load|full_load|unsafe_load|safe_dump|dump)\(")
    offenders = []
    for folder, _, files in os.walk(os.path.join(ROOT, "planner")):
        for name in files:
            path = os.path.join(folder, name)
            if name.endswith(".py") and not path.endswith(os.path.join("io", "yamlio.py")):
                with open(path, encoding="utf-8") as f:
                    if calls.search(f.read()):
                        offenders.append(os.path.relpath(path, ROOT))
    assert offenders == []


# -- every reader on its bundled files, floats in YAML 1.2 form -------------------------------


def exponent_form(x: float) -> str:
    """`x` as digits and an exponent without a dot (`0.35` -> `35E-2`): YAML 1.2 only."""
    sign, digits, exponent = Decimal(repr(x)).as_tuple()
    return ("-" if sign else "") + "".join(map(str, digits)) + f"E{exponent}"


class _ExponentDumper(yamlio._Dumper):
    """Writes every finite float in `exponent_form`."""


_ExponentDumper.add_representer(
    float,
    lambda d, x: d.represent_scalar(
        "tag:yaml.org,2002:float", exponent_form(x) if math.isfinite(x) else repr(x)
    ),
)


def rewritten(path: str, folder) -> str:
    """A copy of the YAML file at `path` in `folder` with every float in exponent form."""
    out = os.path.join(folder, os.path.basename(path))
    with open(out, "w", encoding="utf-8") as f:
        f.write(_yaml_text(load_yaml(path)))
    with open(out, encoding="utf-8") as f:
        text = f.read()
    assert re.search(r"\b\d+E-?\d+\b", text) and not re.search(r"\d\.\d", text), text[:300]
    return out


def _yaml_text(data) -> str:
    import yaml

    return yaml.dump(data, Dumper=_ExponentDumper, sort_keys=False)


def test_scene_files(tmp_path):
    for name in ("panda_shelf.yaml", "panda_glass_upright.yaml"):
        path = os.path.join(SCENES, name)
        a, b = load_scene(path), load_scene(rewritten(path, tmp_path))
        np.testing.assert_array_equal(a.problem.start, b.problem.start)
        np.testing.assert_array_equal(a.problem.goal.q, b.problem.goal.q)
        for x, y in zip(a.world.obstacles, b.world.obstacles, strict=True):
            assert x.shape == y.shape and np.array_equal(x.pose, y.pose) and x.color == y.color
        assert plan_settings(a) == plan_settings(b)
        assert [c.tolerance for c in a.problem.constraints] == [
            c.tolerance for c in b.problem.constraints
        ]


def test_joint_limits_file(tmp_path):
    path = os.path.join(SCENES, "limits", "panda_joint_limits.yaml")
    assert read_joint_limits(rewritten(path, tmp_path)).entries == read_joint_limits(path).entries
    short = tmp_path / "short.yaml"
    short.write_text("joint_limits: {panda_joint1: {max_acceleration: 5e0, max_jerk: 1E3}}\n")
    (entry,) = read_joint_limits(short).entries.values()
    assert entry.max_acceleration == 5.0 and entry.max_jerk == 1000.0


def test_bench_spec(tmp_path):
    spec = tmp_path / "spec.yaml"
    shelf = os.path.join(SCENES, "panda_shelf.yaml")
    spec.write_text(
        f"name: s\nproblems: [{{scenes: {shelf}}}]\nplanners: [RRTConnect]\n"
        "time_limit: 5e0\nsimplify_time: 1E-1\n"
    )
    s = load_spec(spec)
    assert s.time_limit == 5.0 and s.simplify_time == 0.1


@needs_mbm
def test_moveit_scene_and_request(tmp_path):
    folder = os.path.join(MBM, "problems", "bookshelf_small_panda")
    paths = [os.path.join(folder, f"{kind}0001.yaml") for kind in ("scene", "request")]
    problems = []
    for scene, request in (paths, [rewritten(p, tmp_path) for p in paths]):
        r = read_motion_plan_request(request)
        robot = robot_for_request(
            r, os.path.join(MBM, "panda.urdf"), os.path.join(MBM, "panda.srdf")
        )
        problems.append(problem_from_moveit(robot, read_planning_scene(scene), r))
    a, b = problems
    np.testing.assert_array_equal(a.start, b.start)
    np.testing.assert_array_equal(a.goal.q, b.goal.q)
    assert len(a.world.obstacles) == len(b.world.obstacles) > 0
    for x, y in zip(a.world.obstacles, b.world.obstacles, strict=True):
        assert x.shape == y.shape and np.array_equal(x.pose, y.pose)
