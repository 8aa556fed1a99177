"""Every command answers: exit codes 0/1/2/3, one-line errors and warnings, outputs checked first.

One test per kind of bad command line (what a file may hold is in tests/test_inputs_files.py,
the property test over mutated files in tests/test_inputs_property.py).
"""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys

import pytest

import planner.cli.first_run as first_run
from planner import __version__
from planner.cli import main
from tests.conftest import BOUNDED_ARGS, MBM, ROOT, SCENES, needs_mbm

SHELF = os.path.join(SCENES, "panda_shelf.yaml")
FETCH = os.path.join(ROOT, "..", "shared", "mbm", "fetch")
needs_fetch = pytest.mark.skipif(
    not os.path.isfile(os.path.join(FETCH, "fetch.urdf")), reason="../shared/mbm/fetch is absent"
)
IK = ["ik", "--robot", "panda", "--frame", "panda_link8", "--quat", "1", "0", "0", "0"]


def _error_line(err: str, command: str = "plan") -> str:
    """The one error line of stderr (warning lines aside); fails unless there is exactly one."""
    lines = [
        line for line in err.splitlines() if not line.startswith(f"planner {command}: warning")
    ]
    assert len(lines) == 1, err
    return lines[0]


def _shelf_with(tmp_path, old: str, new: str) -> str:
    text = open(SHELF).read()
    assert old in text
    path = tmp_path / "scene.yaml"
    path.write_text(text.replace(old, new, 1))
    return str(path)


def test_a_word_for_the_time_limit_is_one_line_naming_the_file(tmp_path, capsys):
    path = _shelf_with(tmp_path, "time_limit: 10", "time_limit: ten")
    assert main(["plan", path]) == 2
    line = _error_line(capsys.readouterr().err)
    assert line == (
        f"planner plan: error: {path}: time_limit: expected a positive number of seconds "
        "(inf: until found), got 'ten'"
    )


@pytest.mark.parametrize("option", ["--json", "--html"])
def test_plan_checks_its_output_paths_before_planning(tmp_path, capsys, option):
    assert main(["plan", SHELF, option, str(tmp_path)]) == 2
    out, err = capsys.readouterr()
    assert out == ""  # nothing was planned
    assert (
        _error_line(err)
        == f"planner plan: error: {option} {tmp_path}: is a folder: give a file name"
    )


def test_an_output_under_a_file_is_refused(tmp_path, capsys):
    (tmp_path / "f").write_text("")
    assert main(["plan", SHELF, "--json", str(tmp_path / "f" / "r.json")]) == 2
    assert "is a file, not a folder" in _error_line(capsys.readouterr().err)


def test_missing_output_folders_are_made(tmp_path):
    out = tmp_path / "a" / "b" / "r.json"
    assert main(["plan", SHELF, *BOUNDED_ARGS, "--json", str(out)]) == 0
    assert out.is_file()


def test_ik_checks_its_output_path_before_solving(tmp_path, capsys):
    assert main([*IK, "--xyz", "0.4", "0", "0.4", "--json", str(tmp_path)]) == 2
    assert _error_line(capsys.readouterr().err, "ik").endswith("is a folder: give a file name")


def test_ik_refuses_a_pose_out_of_reach_whatever_its_time_budget(capsys):
    assert main([*IK, "--xyz", "3", "0", "0.5", "--time-budget", "1e300"]) == 2
    line = _error_line(capsys.readouterr().err, "ik")
    assert re.fullmatch(
        r"planner ik: error: pose goal for 'panda_link8' is outside the workspace: "
        r"\d\.\d{3} m beyond the arm's reach of \d\.\d{3} m from its first joint",
        line,
    )


def test_report_refuses_an_existing_file_as_its_folder(tmp_path, capsys):
    out = tmp_path / "report"
    out.write_text("")
    assert main(["report", str(tmp_path / "missing.db"), "--out", str(out)]) == 2
    assert _error_line(capsys.readouterr().err, "report") == (
        f"planner report: error: --out {out}: is a file: give a folder"
    )


def test_view_refuses_a_port_in_use_with_one_line(capsys):
    with socket.create_server(("127.0.0.1", 0)) as taken:
        port = taken.getsockname()[1]
        assert main(["view", SHELF, "--port", str(port)]) == 2
    line = _error_line(capsys.readouterr().err, "view")
    assert line.startswith(f"planner view: error: --port: cannot listen on 127.0.0.1:{port} (")
    assert line.endswith("): choose another port")


def test_bench_refuses_a_seed_a_database_cannot_store_before_any_work(tmp_path, capsys):
    spec = tmp_path / "spec.yaml"
    spec.write_text(f"problems: [{{scenes: {SHELF}}}]\nplanners: [RRTConnect]\n")
    spec.write_text(spec.read_text() + "seeds: [99999999999999999999]\n")
    db = tmp_path / "r.db"
    assert main(["bench", str(spec), "--out", str(db), "--quiet"]) == 2
    line = _error_line(capsys.readouterr().err, "bench")
    assert line == (
        f"planner bench: error: {spec}: seeds: expected an integer <= 9223372036854775807, "
        "got 99999999999999999999"
    )
    assert not db.exists()


def test_bench_counts_invalid_inputs_and_exits_2_when_nothing_was_valid(tmp_path, capsys):
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    spec = tmp_path / "spec.yaml"
    spec.write_text(f"problems: [{{scenes: {empty}}}]\nplanners: [RRTConnect]\n")
    code = main(["bench", str(spec), "--out", str(tmp_path / "r.db"), "--quiet", "--workers", "1"])
    err = capsys.readouterr().err
    assert code == 2
    assert "1 written (0 solved, 1 invalid input, 0 failed)" in err
    assert (
        f"planner bench: first invalid input: empty: could not build the problem: {empty}: "
        "empty file"
    ) in err


def test_a_huge_time_limit_on_the_command_line_plans(capsys):
    assert main(["plan", SHELF, "--time-limit", "1e10"]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("solved in")
    assert (
        err == "planner plan: warning: time_limit 1e+10 s is capped at 1e+09 s (about 31.7 years)\n"
    )


def test_internal_errors_exit_3_with_one_line_and_a_hint(capsys, monkeypatch):
    def broken(problem, settings):
        raise ZeroDivisionError("something inside")

    monkeypatch.setattr(first_run, "plan", broken)
    assert main(["plan", SHELF]) == 3
    assert capsys.readouterr().err == (
        "planner plan: internal error: ZeroDivisionError: something inside "
        "(rerun with --debug for the traceback)\n"
    )
    assert main(["plan", SHELF, "--debug"]) == 3
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "in broken" in err


def test_version_and_usage_errors():
    proc = subprocess.run(
        [sys.executable, "-m", "planner", "--version"], capture_output=True, text=True, timeout=60
    )
    assert (proc.returncode, proc.stdout) == (0, f"planner {__version__}\n")
    proc = subprocess.run(
        [sys.executable, "-m", "planner", "plan", SHELF, "--seed", "x"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert proc.stderr == (
        "planner plan: error: argument --seed: expected an integer, got 'x' "
        "(see planner plan --help)\n"
    )


@needs_mbm
def test_moveit_input_without_an_srdf_says_where_groups_come_from(capsys):
    folder = os.path.join(MBM, "problems", "box_panda")
    argv = ["plan", "--urdf", os.path.join(MBM, "panda.urdf")]
    argv += ["--moveit-scene", os.path.join(folder, "scene0001.yaml")]
    argv += ["--moveit-request", os.path.join(folder, "request0001.yaml")]
    assert main(argv) == 2
    assert _error_line(capsys.readouterr().err) == (
        "planner plan: error: planning group: 'panda_arm' needs an SRDF (groups come from one): "
        "give --srdf"
    )
    assert main([*argv, "--srdf", os.path.join(MBM, "panda.urdf")]) == 2
    assert "panda.urdf: defines no planning group (is it an SRDF?)" in capsys.readouterr().err


@needs_fetch
def test_real_fetch_data_plans_as_it_comes_with_one_line_per_warning(tmp_path):
    folder = os.path.join(FETCH, "problems", "table_under_pick_fetch")
    argv = ["plan", "--urdf", os.path.join(FETCH, "fetch.urdf")]
    argv += ["--srdf", os.path.join(FETCH, "fetch.srdf"), "--check-budget", "20000"]
    argv += ["--moveit-scene", os.path.join(folder, "scene0001.yaml")]
    argv += ["--moveit-request", os.path.join(folder, "request0001.yaml")]
    proc = subprocess.run(
        [sys.executable, "-m", "planner", *argv], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode in (0, 1), proc.stderr
    # progress lines ("planner: compiling ...", "planner: building sphere covers ...") aside
    warnings = [w for w in proc.stderr.splitlines() if not w.startswith("planner: ")]
    assert all(w.startswith("planner plan: warning: ") for w in warnings), proc.stderr
    assert warnings == [
        "planner plan: warning: scene robot_state: ignoring joint(s) this robot does not have: "
        "l_wheel_joint, r_wheel_joint",
        "planner plan: warning: request start_state: ignoring joint(s) this robot does not "
        "have: l_wheel_joint, r_wheel_joint",
        "planner plan: warning: start: clamped onto the joint limits (within 0.0001): "
        "wrist_roll_joint -3.141592653589793 -> -3.14159",
        "planner plan: warning: planner_id 'BKPIECEGood': planning with BKPIECE1, the planner "
        "it is configured from",
        "planner plan: warning: motion plan request: ignoring num_planning_attempts 2 (one "
        "attempt is made)",
    ]
    assert "(BKPIECE1, seed 0)" in proc.stdout
