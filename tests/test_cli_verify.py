"""`planner verify`: certified paths pass, colliding ones are located, any joint order works."""

from __future__ import annotations

import json
import os
import re

import numpy as np
import pytest

from planner.cli import main
from planner.collision import make_checker
from planner.io.scene import load_scene
from planner.planning.motion import interpolate_path
from tests.conftest import MBM, SCENES, needs_mbm

SHELF = os.path.join(SCENES, "panda_shelf.yaml")


@pytest.fixture(scope="module")
def shelf():
    return load_scene(SHELF)


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    out = tmp_path_factory.mktemp("plan") / "r.json"
    assert main(["plan", SHELF, "--seed", "1", "--json", str(out)]) == 0
    return json.loads(out.read_text())


def _write(tmp_path, names, rows, name="p.json"):
    f = tmp_path / name
    f.write_text(
        json.dumps({"joint_names": list(names), "path": [list(map(float, r)) for r in rows]})
    )
    return str(f)


def test_a_planned_path_is_certified_segment_by_segment(planned, tmp_path, capsys):
    out = tmp_path / "v.json"
    path = _write(tmp_path, planned["joint_names"], planned["path"])
    assert main(["verify", SHELF, "--path", path, "--json", str(out)]) == 0
    assert capsys.readouterr().out.startswith("certified:")
    d = json.loads(out.read_text())
    assert d["certified"] is True and d["method"] == "certificate"
    assert [s["index"] for s in d["segments"]] == list(range(len(planned["path"]) - 1))
    assert all(s["certified"] for s in d["segments"])
    assert main(["verify", SHELF, "--path", path, "--independent"]) == 0


def test_a_colliding_segment_is_located_with_its_pair(shelf, tmp_path, capsys):
    """Start to goal in a straight line runs the hand through the shelf board."""
    robot, world, p = shelf.robot, shelf.world, shelf.problem
    out = tmp_path / "v.json"
    path = _write(tmp_path, robot.joint_names, [p.start, p.goal.q])
    assert main(["verify", SHELF, "--path", path, "--json", str(out)]) == 1
    line = capsys.readouterr().out
    assert line.startswith("NOT certified: 0 of 1") and "collides at t =" in line
    seg = json.loads(out.read_text())["segments"][0]
    c = seg["collision"]
    assert not seg["certified"] and 0.0 < c["t"] < 1.0 and len(c["pair"]) == 2
    fcl = make_checker(robot, world, "python-fcl")
    assert not fcl.is_valid(np.array(c["state"]))
    # the earliest collision: nothing collides before it (dense python-fcl check)
    before = p.start + (c["t"] - 0.002) * robot.space.difference(p.start, p.goal.q)
    dense = interpolate_path(robot, np.array([p.start, before]), 0.002)
    assert all(fcl.is_valid(q) for q in dense)
    out2 = tmp_path / "i.json"
    assert main(["verify", SHELF, "--path", path, "--independent", "--json", str(out2)]) == 1
    c2 = json.loads(out2.read_text())["segments"][0]["collision"]
    assert abs(c2["t"] - c["t"]) < 0.01


def test_joint_names_may_be_a_subset_in_any_order(planned, shelf, tmp_path, capsys):
    names = planned["joint_names"]
    rows = np.array(planned["path"])
    # the last joint left out: it keeps the scene's start value along the path
    rows[:, -1] = shelf.problem.start[-1]
    order = [5, 0, 3, 1, 4, 2]
    sub = _write(tmp_path, [names[i] for i in order], rows[:, order], "sub.json")
    full = _write(tmp_path, names, rows, "full.json")
    out_sub, out_full = tmp_path / "a.json", tmp_path / "b.json"
    code = main(["verify", SHELF, "--path", sub, "--json", str(out_sub)])
    assert main(["verify", SHELF, "--path", full, "--json", str(out_full)]) == code
    a, b = json.loads(out_sub.read_text()), json.loads(out_full.read_text())
    assert a["segments"] == b["segments"] and a["certified"] == b["certified"]


def test_a_path_of_a_thousand_segments_is_verified_in_one_process(planned, shelf, tmp_path):
    rows = np.array(planned["path"])
    length = sum(np.linalg.norm(b - a) for a, b in zip(rows[:-1], rows[1:], strict=True))
    fine = interpolate_path(shelf.robot, rows, length / 1200)
    assert len(fine) > 1000
    path = _write(tmp_path, planned["joint_names"], fine)
    out = tmp_path / "v.json"
    assert main(["verify", SHELF, "--path", path, "--json", str(out)]) == 0
    assert len(json.loads(out.read_text())["segments"]) == len(fine) - 1


@pytest.mark.parametrize(
    "doc, message",
    [
        ({"joint_names": ["panda_joint9"], "path": [[0.0]]}, "'panda_joint9' is not a joint"),
        ({"joint_names": ["panda_joint1"] * 2, "path": [[0, 0]]}, "named twice"),
        ({"joint_names": ["panda_joint1"], "path": [[0.0, 1.0]]}, r"path\[0\]: expected 1"),
        ({"joint_names": ["panda_joint1"], "path": [["a"]]}, "not a finite number"),
        ({"joint_names": ["panda_joint1"], "path": []}, "'path' is empty"),
        ({"path": [[0.0]]}, "'joint_names' and 'path'"),
    ],
)
def test_bad_path_files_exit_2_with_one_line_naming_the_file(doc, message, tmp_path, capsys):
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(doc))
    assert main(["verify", SHELF, "--path", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bad.json" in err and re.search(message, err), err


def test_a_waypoint_outside_its_limits_is_named(planned, tmp_path, capsys):
    rows = np.array(planned["path"])
    rows[1, 3] = 0.5  # panda_joint4 must be negative
    out = tmp_path / "v.json"
    path = _write(tmp_path, planned["joint_names"], rows)
    assert main(["verify", SHELF, "--path", path, "--json", str(out)]) == 1
    segs = json.loads(out.read_text())["segments"]
    assert "panda_joint4" in segs[0]["reason"] and "panda_joint4" in segs[1]["reason"]


@needs_mbm
def test_a_moveit_problem_is_verified_from_its_messages(tmp_path):
    folder = os.path.join(MBM, "problems", "box_panda")
    urdf, srdf = os.path.join(MBM, "panda.urdf"), os.path.join(MBM, "panda.srdf")
    moveit = ["--urdf", urdf, "--srdf", srdf, "--moveit-scene", f"{folder}/scene0001.yaml"]
    request = ["--moveit-request", f"{folder}/request0001.yaml"]
    out = tmp_path / "r.json"
    assert main(["plan", *moveit, *request, "--json", str(out)]) == 0
    assert main(["verify", *moveit, *request, "--path", str(out)]) == 0
    assert main(["verify", *moveit, "--group", "panda_arm", "--path", str(out)]) == 0
