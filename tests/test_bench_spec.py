"""Experiment specs: parsing, defaults, and an error naming the problem for every mistake."""

from __future__ import annotations

import os
import textwrap

import numpy as np
import pytest

from planner.bench import expand_sources, load_spec
from planner.bench.experiment import run_tasks
from planner.bench.problems import ProblemLoader
from planner.bench.runs import execute_run
from planner.errors import InvalidValue, SceneFileError
from planner.kinematics.kinematics import Kinematics
from planner.planning.goals import PoseGoal
from tests.conftest import CHECK_BUDGET, MBM, ROOT, needs_mbm

SHELF = os.path.join(ROOT, "scenes", "panda_shelf.yaml")


def write(tmp_path, text: str, name: str = "spec.yaml") -> str:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return str(path)


def spec_text(**extra: str) -> str:
    base = {"problems": f"[{{scenes: {SHELF}}}]", "planners": "[RRTConnect]"}
    base.update(extra)
    return "\n".join(f"{k}: {v}" for k, v in base.items()) + "\n"


def test_minimal_spec_defaults(tmp_path):
    spec = load_spec(write(tmp_path, spec_text()))
    assert spec.name == "spec"
    assert spec.seeds == (0,)
    assert spec.time_limit == 10.0 and spec.goal == "joint" and spec.recheck.enabled
    [config] = spec.planners
    assert (config.label, config.planner, config.time_limit) == ("RRTConnect", "RRTConnect", 10.0)
    settings = spec.plan_settings(config, 7)
    assert settings.seed == 7 and settings.planner == "RRTConnect"
    assert spec.hard_limit(config) == 10.0 + 1.0 + 10.0


def test_several_configurations_of_one_planner(tmp_path):
    spec = load_spec(
        write(
            tmp_path,
            spec_text(
                planners="[RRTConnect,"
                " {planner: RRTConnect, settings: {range: 0.5}, time_limit: 2},"
                " {planner: RRTConnect, settings: {range: 0.5}, label: short}]",
                repeats="3",
                seed="4",
                time_limit="3",
            ),
        )
    )
    labels = [c.label for c in spec.planners]
    assert labels == ["RRTConnect", "RRTConnect(range=0.5)", "short"]
    assert spec.planners[1].settings.range == 0.5
    assert [c.time_limit for c in spec.planners] == [3.0, 2.0, 3.0]
    assert spec.seeds == (4, 5, 6)


def test_relative_paths_and_native_scene_sets(tmp_path):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    for n in ("a", "b"):
        (scenes / f"{n}.yaml").write_text(open(SHELF).read())
    spec = load_spec(write(tmp_path, spec_text(problems="[{scenes: 'scenes/*.yaml', name: mine}]")))
    [s] = expand_sources(spec)
    assert s.name == "mine"
    assert [p.problem_id for p in s.problems] == ["a", "b"]
    assert s.problems[0].scene == str(scenes / "a.yaml")


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            {"planers": "[RRT]"},
            "unknown key 'planers' in spec; known keys: check_budget, clearance, description",
        ),
        (
            {"planners": "[{planner: RRTConnect, settings: {rnage: 1}}]"},
            "unknown key 'rnage' in settings of planner RRTConnect; "
            "known keys: compiled, exploration, range",
        ),
        (
            {"planners": "[{planner: RRTConnect, setting: {}}]"},
            "unknown key 'setting' in planners[0]",
        ),
        ({"planners": "[RRTFast]"}, "unknown planner 'RRTFast'; known: AORRTC, BFMT"),
        ({"planners": "[RRTConnect, RRTConnect]"}, "two configurations are labelled 'RRTConnect'"),
        ({"planners": "[]"}, "planners: expected a non-empty list"),
        ({"seeds": "[0, 1]", "repeats": "2"}, "give either `seeds` or `repeats`"),
        ({"seeds": "[0, 0]"}, "repeated seed"),
        ({"seeds": "[-1]"}, "expected an integer >= 0"),
        ({"repeats": "0"}, "repeats: expected an integer >= 1"),
        ({"time_limit": "0"}, "time_limit: expected a positive number"),
        ({"goal": "tsr"}, "goal: expected one of joint, pose"),
        ({"motion": "{backend: bullet}"}, "unknown collision backend 'bullet'"),
        ({"motion": "{step: 1}"}, "unknown key 'step' in motion; known keys: backend, certify"),
        ({"recheck": "{step: -1}"}, "recheck.step: expected a positive number"),
        ({"problems": "[{moveit: a, scenes: b}]"}, "needs exactly one of `moveit`"),
        ({"problems": "[{scenes: x.yaml, indices: [1]}]"}, "indices: only for `moveit` sources"),
        ({"problems": "[{scenes: x.yaml, robot: {urdf: a}}]"}, "only for `moveit` sources"),
        (
            {"problems": "[{moveit: x, robot: {srdf: a}}]"},
            "missing key 'urdf' in problems[0].robot",
        ),
        ({"problems": "[{scenes: x.yaml, limit: 0}]"}, "limit: expected an integer >= 1"),
    ],
)
def test_spec_errors_name_the_problem(tmp_path, extra, message):
    path = write(tmp_path, spec_text(**extra))
    with pytest.raises(SceneFileError) as e:
        load_spec(path)
    assert path in str(e.value)
    assert message in str(e.value)


def test_missing_sections_and_bad_files(tmp_path):
    with pytest.raises(SceneFileError, match="missing key 'planners' in spec"):
        load_spec(write(tmp_path, f"problems: [{{scenes: {SHELF}}}]\n"))
    with pytest.raises(SceneFileError, match="empty file"):
        load_spec(write(tmp_path, ""))
    with pytest.raises(SceneFileError, match="top level must be a mapping"):
        load_spec(write(tmp_path, "- a\n- b\n"))
    with pytest.raises(SceneFileError, match="file not found"):
        load_spec(str(tmp_path / "nope.yaml"))


def test_pose_goal_kind_plans_to_the_goal_configurations_tip_pose(tmp_path):
    table = os.path.join(ROOT, "tests", "data", "bench_table.yaml")
    spec = load_spec(
        write(
            tmp_path,
            spec_text(
                problems=f"[{{scenes: {table}}}]",
                goal="pose",
                time_limit="30",
                check_budget=str(CHECK_BUDGET),
            ),
        )
    )
    assert spec.check_budget == CHECK_BUDGET
    [task] = run_tasks(spec, expand_sources(spec))
    loader = ProblemLoader()
    problem = loader.problem(task.problem, "pose")
    joint = loader.problem(task.problem, "joint")
    robot = problem.robot
    assert isinstance(problem.goal, PoseGoal) and problem.goal.frame == robot.tip_frame
    np.testing.assert_allclose(
        problem.goal.pose, Kinematics(robot).frame_pose(joint.goal.q, robot.tip_frame)
    )
    rec = execute_run(task, loader)
    assert rec.solved and rec.path_valid, rec.message
    assert problem.goal.satisfied_by(Kinematics(robot).frame_pose(rec.path[-1], robot.tip_frame))


def test_sources_that_match_nothing(tmp_path):
    spec = load_spec(write(tmp_path, spec_text(problems="[{scenes: 'none/*.yaml'}]")))
    with pytest.raises(InvalidValue, match="matches no file"):
        expand_sources(spec)
    folder = tmp_path / "pairs"
    folder.mkdir()
    (folder / "scene0001.yaml").write_text("world: {}\n")
    spec = load_spec(write(tmp_path, spec_text(problems="[{moveit: pairs}]")))
    with pytest.raises(InvalidValue, match="not in the MotionBenchMaker layout"):
        expand_sources(spec)
    spec = load_spec(
        write(tmp_path, spec_text(problems="[{moveit: pairs, robot: {urdf: arm.urdf}}]"))
    )
    with pytest.raises(InvalidValue, match="has no request0001.yaml"):
        expand_sources(spec)
    (folder / "request0001.yaml").write_text("group_name: arm\n")
    [s] = expand_sources(spec)
    assert s.problems[0].robot.urdf == str(tmp_path / "arm.urdf")


def test_cli_reports_spec_errors_in_one_line(tmp_path, capsys):
    from planner.cli import main

    rc = main(
        ["bench", write(tmp_path, spec_text(planners="[Nope]")), "--out", str(tmp_path / "r.db")]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert err[0].startswith("planner bench: error:") and "unknown planner 'Nope'" in err[0]
    assert not (tmp_path / "r.db").exists()


@needs_mbm
def test_mbm_folders_expand_to_one_set_per_family(tmp_path):
    problems = os.path.join(MBM, "problems")
    spec = load_spec(
        write(
            tmp_path,
            spec_text(
                problems=f"[{{moveit: '{problems}/*', limit: 2}},"
                f" {{moveit: '{problems}/box_panda', indices: [7],"
                " name: box7}]"
            ),
        )
    )
    sets = expand_sources(spec)
    families = sorted(os.listdir(problems))
    assert [s.name for s in sets] == [*families, "box7"]
    assert all(len(s.problems) == 2 for s in sets[:-1])
    assert sets[0].problems[0].problem_id == f"{families[0]}/0001"
    assert sets[-1].problems[0].problem_id == "box_panda/0007"
    problem = ProblemLoader().problem(sets[-1].problems[0], "joint")
    assert problem.name == "box_panda/0007" and problem.robot.dof == 7
