"""`planner plan --trajectory` and `planner cartesian`: JSON, MoveIt YAML, exit codes, the pick."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import yaml

from planner.cli import main
from tests.conftest import BOUNDED_ARGS, MBM, SCENES, needs_mbm
from tests.test_viz import animation_clips, keys, page_commands

PICK = os.path.join(SCENES, "panda_pick.yaml")
BOX = os.path.join(SCENES, "panda_box.yaml")
GRASP = ["0.55", "0.0", "0.09", "1", "0", "0", "0"]  # TCP at the can's grasp point, down


@pytest.fixture(scope="module")
def above(tmp_path_factory):
    """`planner plan scenes/panda_pick.yaml --trajectory --json above.json` (the README)."""
    out = tmp_path_factory.mktemp("pick") / "above.json"
    assert main(["plan", PICK, *BOUNDED_ARGS, "--trajectory", "--json", str(out)]) == 0
    return out


def test_plan_trajectory_json(above):
    d = json.loads(above.read_text())
    t = d["trajectory"]
    assert t["joint_names"] == d["joint_names"] and t["duration"] > 0
    pts = t["points"]
    assert pts[0]["positions"] == d["path"][0] and pts[-1]["positions"] == d["path"][-1]
    assert pts[0]["velocities"] == [0.0] * 7 and pts[-1]["velocities"] == [0.0] * 7
    assert pts[-1]["time_from_start"] == t["duration"]
    assert np.allclose(np.diff([p["time_from_start"] for p in pts[:-1]]), 0.01)
    v = np.array([p["velocities"] for p in pts])
    assert np.all(np.abs(v) <= np.array(t["limits"]["max_velocity"]) * (1 + 1e-9))
    assert t["certified"] is True and t["method"] == "time-optimal"


def test_plan_moveit_trajectory_scaling_and_the_default_warning(tmp_path, capsys):
    out = tmp_path / "traj.yaml"
    argv = ["plan", BOX, *BOUNDED_ARGS, "--moveit-trajectory", str(out)]
    argv += ["--velocity-scaling", "0.5"]
    assert main(argv + ["--sample-dt", "0.05", "--jerk-limited"]) == 0
    err = capsys.readouterr().err
    assert "warning: no acceleration limit for panda_joint1" in err  # the box scene gives none
    msg = yaml.safe_load(out.read_text())
    points = msg["joint_trajectory"]["points"]
    assert points[1]["time_from_start"] == {"sec": 0, "nanosec": 50_000_000}
    v = np.array([p["velocities"] for p in points])
    assert np.abs(v).max() <= 0.5 * 2.61 + 1e-9


def test_joint_limits_file_on_the_command_line(tmp_path):
    limits = tmp_path / "limits.yaml"
    limits.write_text("joint_limits: {panda_joint1: {max_velocity: 0.3, max_acceleration: 1.0}}\n")
    out = tmp_path / "r.json"
    assert (
        main(
            [
                "plan",
                BOX,
                *BOUNDED_ARGS,
                "--trajectory",
                "--joint-limits",
                str(limits),
                "--json",
                str(out),
            ]
        )
        == 0
    )
    t = json.loads(out.read_text())["trajectory"]
    assert t["limits"]["max_velocity"][0] == 0.3 and t["limits"]["max_acceleration"][0] == 1.0
    v = np.array([p["velocities"] for p in t["points"]])
    assert np.abs(v[:, 0]).max() <= 0.3 + 1e-9


@pytest.mark.parametrize(
    "content, message",
    [
        ("joint_limits: {panda_joint9: {max_velocity: 1}}", "unknown joint 'panda_joint9'"),
        ("joint_limits: {panda_joint1: {max_acceleration: -1}}", "must be positive"),
        ("joint_limits: {panda_joint1: {max_acceleration: .nan}}", "nan"),
        ("joint_limit: {}", "unknown key 'joint_limit'"),
    ],
)
def test_bad_limits_file_exit_2_with_one_line(tmp_path, capsys, content, message):
    limits = tmp_path / "limits.yaml"
    limits.write_text(content + "\n")
    assert main(["plan", BOX, "--trajectory", "--joint-limits", str(limits)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


def test_bad_scaling_is_an_argument_error(capsys):
    with pytest.raises(SystemExit) as e:
        main(["plan", BOX, "--trajectory", "--velocity-scaling", "1.5"])
    assert e.value.code == 2
    assert "(0, 1]" in capsys.readouterr().err


def test_cartesian_approach_trajectory_and_playback(above, tmp_path, capsys):
    """The README's pick: free-space plan above the can, straight down, timed, played."""
    out, html = tmp_path / "approach.json", tmp_path / "approach.html"
    argv = ["cartesian", PICK, "--start-from", str(above), "--frame", "panda_hand_tcp"]
    argv += ["--waypoint", *GRASP, "--trajectory", "--json", str(out), "--html", str(html)]
    assert main(argv) == 0
    assert "cartesian path complete: fraction 1.0000" in capsys.readouterr().out
    d = json.loads(out.read_text())
    start = json.loads(above.read_text())["path"][-1]
    assert d["complete"] and d["fraction"] == 1.0 and d["path"][0] == start
    assert d["max_line_deviation"] <= 1e-3 and d["max_orientation_deviation"] <= 0.01
    assert d["trajectory"]["points"][-1]["positions"] == d["path"][-1]
    page = html.read_text()
    assert 'id="planner-velocities"' in page and 'id="planner-cursor"' in page
    clips = animation_clips(page_commands(page))
    clip = next(iter(clips.values()))
    k = keys(clip, ".position")
    assert clip["fps"] == 100  # real time: the scrub bar's seconds are the trajectory's
    assert (len(k) - 1) / clip["fps"] == pytest.approx(d["trajectory"]["duration"], abs=0.011)


def test_cartesian_partial_and_bad_input_exit_codes(tmp_path, above, capsys):
    out = tmp_path / "down.json"
    argv = ["cartesian", PICK, "--start-from", str(above), "--frame", "panda_hand_tcp"]
    deep = ["0.55", "0.0", "-0.01", "1", "0", "0", "0"]  # 20 cm down: onto the can
    assert main(argv + ["--waypoint", *deep, "--json", str(out)]) == 1
    d = json.loads(out.read_text())
    assert not d["complete"] and d["stop"] == "collision" and 0.3 < d["fraction"] < 0.8
    capsys.readouterr()
    far = ["3.0", "0.0", "0.5", "1", "0", "0", "0"]
    assert main(argv + ["--waypoint", *far]) == 2
    assert "outside the workspace" in capsys.readouterr().err
    assert main(argv + ["--waypoint", "0.5", "0", "0.3", "0", "0", "0", "0"]) == 2
    assert "quaternion" in capsys.readouterr().err
    assert main(["cartesian", PICK, "--frame", "nope", "--waypoint", *GRASP]) == 2
    assert "unknown frame 'nope'" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(["cartesian", PICK, "--waypoint", "0.5", "0", "0.3"])
    assert e.value.code == 2


def test_readme_pick_in_python(monkeypatch):
    """The README's Python pick runs; the robot rests above the can and goes straight down."""
    readme = open(os.path.join(os.path.dirname(SCENES), "README.md"), encoding="utf-8").read()
    block = readme.split("```python\nfrom planner import load_scene, plan, plan_settings, viz")[1]
    code = "from planner import load_scene, plan, plan_settings, viz" + block.split("```")[0]
    shown = []
    monkeypatch.setattr("planner.viz.show", lambda *a, **k: shown.append(a))
    scope: dict = {}
    monkeypatch.chdir(os.path.dirname(SCENES))
    exec(compile(code, "README.md", "exec"), scope)  # noqa: S102 (our own README)
    traj, above = scope["traj"], scope["above"]
    assert shown and shown[0][2] is traj
    assert traj.certification.stops >= 1
    s = traj.sample(traj.times(0.001))
    i = int(np.argmin(np.linalg.norm(s.positions - above.path[-1], axis=1)))
    assert np.linalg.norm(s.positions[i] - above.path[-1]) < 1e-4
    assert np.abs(s.velocities[i]).max() < 0.05  # at rest above the can (within 1 ms)
    assert scope["down"].complete


@needs_mbm
def test_moveit_request_scaling_factors_are_used(tmp_path):
    folder = os.path.join(MBM, "problems", "table_pick_panda")
    request = yaml.safe_load(open(os.path.join(folder, "request0001.yaml")))
    request["max_velocity_scaling_factor"] = 0.5
    request["max_acceleration_scaling_factor"] = 0.25
    req = tmp_path / "request.yaml"
    req.write_text(yaml.safe_dump(request))
    out = tmp_path / "r.json"
    argv = ["plan", "--urdf", os.path.join(MBM, "panda.urdf"), "--srdf"]
    argv += [os.path.join(MBM, "panda.srdf"), "--moveit-scene"]
    argv += [os.path.join(folder, "scene0001.yaml"), "--moveit-request", str(req)]
    argv += [
        *BOUNDED_ARGS,
        "--trajectory",
        "--joint-limits",
        os.path.join(SCENES, "limits", "panda_joint_limits.yaml"),
    ]
    assert main(argv + ["--json", str(out)]) == 0
    lim = json.loads(out.read_text())["trajectory"]["limits"]
    assert lim["velocity_scaling"] == 0.5 and lim["acceleration_scaling"] == 0.25
    assert lim["max_acceleration"][0] == pytest.approx(0.25 * 15)
