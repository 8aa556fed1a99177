"""`planner plan`: JSON output, exit codes, one-line errors, the MoveIt form."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from planner.cli import main
from tests.conftest import BOUNDED_ARGS, MBM, ROOT, SCENES, needs_mbm

SHELF = os.path.join(SCENES, "panda_shelf.yaml")


def test_plan_writes_the_result_as_json(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["plan", SHELF, "--seed", "3", *BOUNDED_ARGS, "--json", str(out)]) == 0
    assert "solved in" in capsys.readouterr().out
    d = json.loads(out.read_text())
    assert d["solved"] is True and d["planner"] == "RRTConnect"
    assert d["joint_names"][0] == "panda_joint1" and len(d["path"][0]) == 7
    for key in ("planning_time", "simplify_time", "path_length", "validity_checks"):
        assert isinstance(d[key], int | float)


@pytest.mark.parametrize("limit", [["--time-limit", "0.0001"], ["--check-budget", "20"]])
def test_exit_code_1_when_no_path_within_the_limit(limit, capsys):
    assert main(["plan", SHELF, *limit]) == 1
    assert "no path: no path found within" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["plan", "missing.yaml"], "missing.yaml: file not found"),
        (
            ["plan", SHELF, "--planner", "RRTConect"],
            "unknown planner 'RRTConect'; known: .*RRTConnect",
        ),
        (["plan", SHELF, "--time-limit", "-1"], "time_limit"),
        (["plan"], "need SCENE"),
    ],
)
def test_bad_input_exit_code_2_with_one_line(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    import re

    assert re.search(message, err), err


def test_start_in_collision_message_names_the_pair(tmp_path, capsys):
    text = open(SHELF).read()
    old = "{name: box_on_table, box: [0.12, 0.12, 0.12], pose: {xyz: [0.35, -0.45, 0.06]}"
    assert old in text
    bad = tmp_path / "bad.yaml"  # the box moved onto the hand of the start configuration
    bad.write_text(
        text.replace(
            old, "{name: box_on_table, box: [0.3, 0.3, 0.2], pose: {xyz: [0.7, 0.1, 0.33]}"
        )
    )
    assert main(["plan", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "start is in collision" in err and "box_on_table" in err


def test_no_traceback_from_the_real_command(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("robot: {name: panda}\nstart: [0, 0]\ngoal: [0, 0]\n")
    proc = subprocess.run(
        [sys.executable, "-m", "planner", "plan", str(bad)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert "expected 7 values" in proc.stderr


@needs_mbm
def test_moveit_form_on_an_mbm_problem(tmp_path):
    out = tmp_path / "r.json"
    folder = os.path.join(MBM, "problems", "cage_panda")
    code = main(
        [
            "plan",
            "--urdf",
            os.path.join(MBM, "panda.urdf"),
            "--srdf",
            os.path.join(MBM, "panda.srdf"),
            "--moveit-scene",
            os.path.join(folder, "scene0003.yaml"),
            "--moveit-request",
            os.path.join(folder, "request0003.yaml"),
            *BOUNDED_ARGS,
            "--json",
            str(out),
        ]
    )
    assert code == 0
    d = json.loads(out.read_text())
    assert d["solved"] and len(d["joint_names"]) == 7
