"""`planner ik`: its JSON, families, exit codes 1 and 2 with one-line errors."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from planner.cli import main
from planner.errors import NoIkSolution
from planner.kinematics.kinematics import Kinematics
from planner.model.spatial import pose_from_xyz_quat
from tests.conftest import MBM, needs_mbm

POSE = ["--xyz", "0.45", "0.1", "0.45", "--quat", "1", "0", "0", "0"]  # hand pointing down
# solves bounded by iterations, not by the clock
COUNTED = ["--time-budget", "60", "--iteration-budget", "500"]
PANDA_IK = ["ik", "--robot", "panda", "--frame", "panda_link8", *POSE, *COUNTED]


def _check_on_target(panda, q, frame="panda_link8"):
    T = pose_from_xyz_quat([0.45, 0.1, 0.45], [1, 0, 0, 0])
    np.testing.assert_allclose(Kinematics(panda).frame_pose(np.array(q), frame), T, atol=2e-5)
    assert panda.space.within_limits(np.array(q))


def test_ik_writes_joint_names_and_solutions(panda, tmp_path, capsys):
    out = tmp_path / "ik.json"
    assert main([*PANDA_IK, "--json", str(out)]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 1
    d = json.loads(out.read_text())
    assert d["joint_names"] == panda.joint_names
    assert len(d["solutions"]) == 1 and d["solutions"][0]["family"] is None
    _check_on_target(panda, d["solutions"][0]["q"])


@pytest.mark.parametrize("method", ["pinv", "wpinv", "sdls"])
def test_ik_method_by_name(panda, tmp_path, method):
    out = tmp_path / "ik.json"
    argv = [
        *PANDA_IK,
        "--method",
        method,
        "--json",
        str(out),
    ]
    assert main(argv) == 0
    assert json.loads(out.read_text())["method"] == method
    _check_on_target(panda, json.loads(out.read_text())["solutions"][0]["q"])


def test_ik_families_give_one_solution_per_family(panda, tmp_path, capsys):
    out = tmp_path / "ik.json"
    argv = [
        *PANDA_IK,
        "--families",
        "--samples",
        "12",
        "--json",
        str(out),
    ]
    assert main(argv) == 0
    sols = json.loads(out.read_text())["solutions"]
    assert len(sols) >= 2
    assert [s["family"] for s in sols] == list(range(len(sols)))
    for s in sols:
        _check_on_target(panda, s["q"])
    assert "family 0:" in capsys.readouterr().out


def test_position_only(panda, tmp_path):
    out = tmp_path / "ik.json"
    argv = [
        "ik",
        "--robot",
        "panda",
        "--frame",
        "panda_hand",
        "--xyz",
        "0.3",
        "-0.3",
        "0.6",
        "--quat",
        "0",
        "0",
        "0",
        "1",
        "--position-only",
        *COUNTED,
        "--json",
        str(out),
    ]
    assert main(argv) == 0
    q = np.array(json.loads(out.read_text())["solutions"][0]["q"])
    np.testing.assert_allclose(
        Kinematics(panda).frame_pose(q, "panda_hand")[:3, 3], [0.3, -0.3, 0.6], atol=1e-5
    )


def test_exit_code_1_when_no_solution_within_the_budget(tmp_path, capsys):
    # Inside the workspace ball, but no solver reaches a tolerance of 1e-300 (a pose out of
    # reach is refused up front: tests/test_inputs_cli.py).
    out = tmp_path / "ik.json"
    argv = [
        "ik",
        "--robot",
        "panda",
        "--frame",
        "panda_link8",
        "--tolerance",
        "1e-300",
        "--xyz",
        "0.5",
        "0",
        "0.5",
        "--quat",
        "0",
        "0",
        "0",
        "1",
        "--iteration-budget",
        "200",
        "--json",
        str(out),
    ]
    assert main(argv) == 1
    assert "no IK solution" in capsys.readouterr().err
    assert json.loads(out.read_text())["solutions"] == []


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--frame", "panda_link9", *POSE], "unknown frame 'panda_link9'; known: .*panda_link8"),
        (
            ["--frame", "panda_link8", *POSE, "--method", "newton"],
            "unknown IK method 'newton'; known: dls",
        ),
        (
            ["--frame", "panda_link8", "--xyz", "0.4", "0", "0.4", "--quat", "0", "0", "0", "0"],
            "quaternion .* has no direction",
        ),
        (["--frame", "panda_link8", *POSE, "--tolerance", "-1"], "must be positive"),
        (["--frame", "panda_link8", *POSE, "--group", "legs"], "unknown group 'legs'"),
    ],
)
def test_exit_code_2_with_a_one_line_message(capsys, extra, message):
    assert main(["ik", "--robot", "panda", *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    import re

    assert re.search(message, err), err


def test_no_ik_solution_carries_its_numbers():
    e = NoIkSolution("panda_link8", 0.3, 1e-5, 0.005)
    assert e.error == 0.3 and e.tolerance == 1e-5
    with pytest.raises(NoIkSolution, match="within 5.0 ms"):
        raise e


@needs_mbm
def test_urdf_and_srdf_input(tmp_path):
    from planner.model.robot import Robot

    urdf, srdf = os.path.join(MBM, "panda.urdf"), os.path.join(MBM, "panda.srdf")
    out = tmp_path / "ik.json"
    argv = [
        "ik",
        "--urdf",
        urdf,
        "--srdf",
        srdf,
        "--group",
        "panda_arm",
        "--frame",
        "panda_link8",
        *POSE,
        *COUNTED,
        "--json",
        str(out),
    ]
    assert main(argv) == 0
    d = json.loads(out.read_text())
    robot = Robot(urdf, srdf, group="panda_arm")
    assert d["joint_names"] == robot.joint_names
    _check_on_target(robot, d["solutions"][0]["q"])


def _targets_file(path, panda, n, seed=0, frame="panda_link8"):
    from planner.model.spatial import quat_xyzw_from_matrix

    kin = Kinematics(panda)
    rng = np.random.default_rng(seed)
    poses = [kin.frame_pose(panda.space.random_configuration(rng), frame) for _ in range(n)]
    items = [
        {"xyz": T[:3, 3].tolist(), "quat": quat_xyzw_from_matrix(T[:3, :3]).tolist()} for T in poses
    ]
    path.write_text(json.dumps({"targets": items}))
    return poses


def test_targets_file_one_result_per_target_in_order(panda, tmp_path, capsys):
    targets, out = tmp_path / "targets.json", tmp_path / "out" / "ik.json"
    poses = _targets_file(targets, panda, 12)
    argv = ["ik", "--robot", "panda", "--frame", "panda_link8", "--targets", str(targets)]
    assert main([*argv, "--time-budget", "1", "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["joint_names"] == panda.joint_names
    assert len(d["results"]) == 12
    for T, r in zip(poses, d["results"], strict=True):
        assert set(r) == {"solved", "q", "time", "iterations", "error"}
        assert r["solved"] and r["error"] <= 1e-5 and r["iterations"] >= 1 and r["time"] > 0
        M = Kinematics(panda).frame_pose(np.array(r["q"]), "panda_link8")
        np.testing.assert_allclose(M, T, atol=2e-5)  # in order: result i is target i's
        assert panda.space.within_limits(np.array(r["q"]))
    assert "12/12 solved" in capsys.readouterr().out


@pytest.mark.parametrize(
    "content, message",
    [
        ('{"targets": [{"xyz": [0.4, 0, 0.4]}]}', r"missing key 'quat' in targets\[0\]"),
        ('{"targets": [{"xyz": [0.4, 0], "quat": [0, 0, 0, 1]}]}', r"targets\[0\]\.xyz"),
        ('{"poses": []}', "unknown key 'poses'"),
        ('{"targets": [{"xyz": [0.4, 0, 0.4], "quat": [0, 0, 0, 1], "rpy": [0, 0, 0]}]}', "rpy"),
        ('{"targets": [', "malformed JSON at line 1"),
    ],
)
def test_a_bad_targets_file_is_named_in_one_line(tmp_path, capsys, content, message):
    import re

    targets = tmp_path / "targets.json"
    targets.write_text(content)
    argv = ["ik", "--robot", "panda", "--frame", "panda_link8", "--targets", str(targets)]
    assert main([*argv, "--json", str(tmp_path / "o.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(targets) in err
    assert re.search(message, err), err


def test_targets_goes_without_a_single_pose_and_needs_json(tmp_path, capsys):
    targets = tmp_path / "t.json"
    targets.write_text('{"targets": []}')
    base = ["ik", "--robot", "panda", "--frame", "panda_link8", "--targets", str(targets)]
    assert main([*base, *POSE, "--json", str(tmp_path / "o.json")]) == 2
    assert main(base) == 2
    assert main(["ik", "--robot", "panda", "--frame", "panda_link8"]) == 2
    assert "--xyz and --quat, or --targets" in capsys.readouterr().err
