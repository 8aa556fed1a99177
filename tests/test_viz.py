"""What a playback page holds (decoded from the page itself), the goal and constraint hooks,
result and database input, and the `planner view` command's handling of bad input."""

from __future__ import annotations

import ast
import base64
import dataclasses
import json
import os
import re
import sqlite3
import textwrap
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

from planner import viz
from planner.bench.stored import problem_of_run, read_run
from planner.cli import main
from planner.errors import InvalidValue, ResultFileError, ResultsDatabaseError, RunNotFound
from planner.kinematics.kinematics import Kinematics
from planner.planning.result import GoalConfigurationReport, GoalReport
from planner.world.world import World
from tests.conftest import BOUNDED_ARGS, SCENES, bounded

SCENE = os.path.join(SCENES, "panda_shelf.yaml")


def page_commands(page: str) -> list[dict]:
    """The meshcat commands a saved page runs, decoded from its base64 msgpack blobs.

    A mesh the page writes once is put back into every command that shows it: its text
    from the page element a `planner_payload` command names, or the command's value.
    """
    blobs = re.findall(r'plannerCommand\("([^"]*)"\)', page)
    elements = dict(
        re.findall(r'<script type="text/plain" id="([^"]+)">(.*?)</script>', page, re.S)
    )
    payloads, commands = {}, []

    def resolve(x):
        if isinstance(x, dict) and list(x) == ["planner_shared"]:
            return payloads[x["planner_shared"]]
        if isinstance(x, dict):
            return {k: resolve(v) for k, v in x.items()}
        return [resolve(v) for v in x] if isinstance(x, list) else x

    for b in blobs:
        c = umsgpack.unpackb(base64.b64decode(b))
        if c["type"] == "planner_payload":
            payloads[c["key"]] = elements[c["element"]] if "element" in c else c["value"]
        else:
            commands.append(resolve(c))
    return commands


def mesh_files(model) -> dict[str, int]:
    """Size [bytes] of each mesh file a Pinocchio geometry model names, once per file."""
    return {
        g.meshPath: os.path.getsize(g.meshPath)
        for g in model.geometryObjects
        if g.meshPath and os.path.isfile(g.meshPath)
    }


def objects(commands: list[dict]) -> dict[str, dict]:
    return {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}


def animation_clips(commands: list[dict]) -> dict[str, dict]:
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    return {a["path"]: a["clip"] for a in anim["animations"]}


def keys(clip: dict, name: str) -> list[dict]:
    (track,) = [t for t in clip["tracks"] if t["name"] == name]
    return track["keys"]


def geometry_positions(robot, q: np.ndarray) -> list[np.ndarray]:
    """World positions of the visual geometries, by Pinocchio's own geometry placement."""
    data, gdata = robot.model.createData(), pin.GeometryData(robot.visual_model)
    pin.forwardKinematics(robot.model, data, robot.space.q_pin(q))
    pin.updateGeometryPlacements(robot.model, data, robot.visual_model, gdata)
    return [gdata.oMg[i].translation.copy() for i in range(robot.visual_model.ngeoms)]


@pytest.fixture(scope="module")
def planned():
    from planner.io.scene import load_scene, plan_settings
    from planner.planning import plan

    spec = load_scene(SCENE)
    result = plan(spec.problem, bounded(plan_settings(spec)))
    assert result.solved
    return spec, result


@pytest.fixture(scope="module")
def page(planned):
    spec, result = planned
    with viz.show(spec.robot, spec, result) as viewer:
        return viewer.static_html(), viewer.duration


def test_page_is_one_offline_file(page):
    html, _ = page
    assert "MeshCat.Viewer" in html  # the viewer's JavaScript is inlined
    assert not re.search(r"<script[^>]+src=|<link[^>]+href=|<img[^>]+src=", html)
    assert 'fetch("data:' not in html  # commands run in order while the page loads
    assert "<title>panda_shelf - planner</title>" in html
    assert f'"commands": {html.count("plannerCommand(")}' in html


def test_page_holds_each_mesh_once(planned, page):
    """A mesh shown by several objects (the two fingers) is in the page once, as its text;
    the page is about the size of its distinct meshes, not of their instances."""
    spec, _ = planned
    html, _ = page
    visual = mesh_files(spec.robot.visual_model)
    (finger,) = [p for p in visual if p.endswith("finger.dae")]
    with open(finger, encoding="utf-8") as f:
        text = f.read()
    shown = [g for g in spec.robot.visual_model.geometryObjects if g.meshPath == finger]
    assert len(shown) == 2 and html.count(text[-4000:]) == 1
    drawn = objects(page_commands(html))
    for g in shown:
        assert drawn[f"/meshcat/planner/robot/{g.name}"]["object"]["data"] == text
    meshcat_js = 1.5e6  # [bytes] the viewer's inlined JavaScript is about 1 MB
    collision = sum(mesh_files(spec.robot.collision_model).values())
    assert len(html) < sum(visual.values()) + 1.34 * collision + meshcat_js + 1e6


def test_ghosts_add_their_poses_not_their_meshes(planned):
    """Each ghost (start, goal, every goal configuration) shows the robot's collision
    meshes: a page with more ghosts grows by their commands, not by copies of the meshes."""
    spec, result = planned
    robot = spec.robot
    rng = np.random.default_rng(3)
    qs = [robot.space.random_configuration(rng) for _ in range(4)]
    collision = sum(mesh_files(robot.collision_model).values())
    assert collision > 50_000  # base64 copies would add 1.34 x this per ghost
    sizes = []
    with viz.show(robot, spec, result, print_url=False) as viewer:
        for k in (0, 4):
            labelled = [(f"f{i}", q) for i, q in enumerate(qs[:k])]
            viewer.draw(robot, spec.world, path=result.path, goal_configurations=labelled)
            sizes.append(len(viewer.static_html()))
            drawn = objects(page_commands(viewer.static_html()))
            assert len([p for p in drawn if p.startswith("/meshcat/planner/ghosts/f")]) == (
                k * robot.collision_model.ngeoms
            )
    assert (sizes[1] - sizes[0]) / 4 < 0.4 * collision


def test_page_draws_robot_obstacles_ghosts_and_trace(planned, page):
    spec, _ = planned
    drawn = objects(page_commands(page[0]))
    names = [g.name for g in spec.robot.visual_model.geometryObjects]
    for n in names:
        assert drawn[f"/meshcat/planner/robot/{n}"]["object"]["type"] == "_meshfile_object"
    for o in spec.world.obstacles:
        obj = drawn[f"/meshcat/planner/obstacles/{o.name}"]
        colour = obj["materials"][0]["color"]
        expected = [round(255 * c) for c in o.color[:3]]
        assert [(colour >> 16) & 255, (colour >> 8) & 255, colour & 255] == expected
    for ghost in ("start", "goal"):
        parts = [p for p in drawn if p.startswith(f"/meshcat/planner/ghosts/{ghost}/")]
        assert len(parts) == spec.robot.collision_model.ngeoms
        material = drawn[parts[0]]["materials"][0]
        assert material["transparent"] and material["opacity"] < 0.5
    assert "/meshcat/planner/trace" in drawn


def test_animation_plays_the_path(planned, page):
    spec, result = planned
    html, duration = page
    robot = spec.robot
    clips = animation_clips(page_commands(html))
    names = [g.name for g in robot.visual_model.geometryObjects]
    assert sorted(clips) == sorted(f"/meshcat/planner/robot/{n}" for n in names)
    first = geometry_positions(robot, result.path[0])
    last = geometry_positions(robot, result.path[-1])
    for i, n in enumerate(names):
        clip = clips[f"/meshcat/planner/robot/{n}"]
        k = keys(clip, ".position")
        assert len(k) == round(duration * clip["fps"]) + 1
        np.testing.assert_allclose(k[0]["value"], first[i], atol=1e-6)
        np.testing.assert_allclose(k[-1]["value"], last[i], atol=1e-6)
    assert 2.0 <= duration <= 20.0


def test_pose_goals_constraint_frames_and_ik_families_are_drawn(planned):
    goals = pytest.importorskip("planner.planning.goals")
    axis = pytest.importorskip("planner.constraints.axis")
    point = pytest.importorskip("planner.constraints.point")
    stack = pytest.importorskip("planner.constraints.stack")
    spec, result = planned
    robot, q_goal = spec.robot, result.path[-1]
    T_goal = Kinematics(robot).frame_pose(q_goal, "panda_hand")
    bounds = np.array([[-0.05, 0.05], [-0.1, 0.1], [0.0, 0.0], [0, 0], [0, 0], [-np.pi, np.pi]])
    T_w = np.eye(4)
    T_w[:3, 3] = [0.7, 0.0, 0.6]
    goal = goals.GoalSet(
        (goals.PoseGoal("panda_hand", T_goal), goals.TSRGoal("panda_hand", T_w, bounds))
    )
    keep_axis = axis.AxisConstraint(
        robot, "panda_hand", [0.0, 0.0, 2.0], [0.0, 0.0, -1.0], angle=0.5
    )
    held = point.PointConstraint(robot, "panda_link7", T_goal[:3, 3], radius=2.0)
    both = stack.StackedConstraint([keep_axis, held])
    reported = {
        "path": result.path.tolist(),
        "goal_configurations": [  # as plan() reports them
            {"q": q_goal.tolist(), "family": "+-+"},
            {"q": (q_goal + 0.01).tolist(), "family": "+-+"},
            {"q": (q_goal - 0.01).tolist(), "family": "alt1:--+"},
        ],
    }
    with viz.show(
        robot, World(), reported, goal=goal, constraints=[both], duration=1.0, print_url=False
    ) as viewer:
        commands = page_commands(viewer.static_html())
    drawn = objects(commands)
    transforms = {
        c["path"]: np.reshape(c["matrix"], (4, 4)).T
        for c in commands
        if c["type"] == "set_transform"
    }  # meshcat sends matrices column-major

    # The pose goal's target frame and the TSR's frame (triads), the TSR's position box.
    assert drawn["/meshcat/planner/goal/pose_0"]["object"]["type"] == "LineSegments"
    np.testing.assert_allclose(transforms["/meshcat/planner/goal/pose_0"], T_goal)
    np.testing.assert_allclose(transforms["/meshcat/planner/goal/pose_1"], T_w)
    box = drawn["/meshcat/planner/goal/region_0"]["geometries"][0]
    assert (box["width"], box["height"], box["depth"]) == pytest.approx((0.1, 0.2, 0.002))
    np.testing.assert_allclose(transforms["/meshcat/planner/goal/region_0"][:3, 3], [0.7, 0, 0.6])

    # The result's goal configurations as ghosts, one per IK family.
    ghosts = {p.split("/")[4] for p in drawn if p.startswith("/meshcat/planner/ghosts/")}
    assert ghosts == {"start", "goal", "family_+-+", "family_alt1:--+"}
    assert viz.result_goal_configurations({"goal_configurations": [[0.0] * 7]})[0][0] == "0"

    # Each stacked constraint's frame rides with the robot; the kept axis is drawn.
    hand = "/meshcat/planner/constraints/c0_0_panda_hand"
    link7 = "/meshcat/planner/constraints/c0_1_panda_link7"
    assert f"{hand}/triad" in drawn and f"{hand}/axis" in drawn
    assert f"{link7}/triad" in drawn and f"{link7}/axis" not in drawn
    clips = animation_clips(commands)
    last = keys(clips[hand], ".position")[-1]["value"]
    np.testing.assert_allclose(last, T_goal[:3, 3], atol=1e-6)
    assert viz.constraint_markers(keep_axis, robot)[0].axis.tolist() == [0.0, 0.0, 1.0]
    assert viz.constraint_markers(object()) == []
    assert viz.goal_markers(None).q is None


def test_goal_configurations_of_a_plan_result_are_read_from_its_goal_report():
    report = GoalReport(
        frame="panda_hand",
        goals_sampled=3,
        goals_per_family={"+-+": 2, "--+": 1},
        ik_attempts=3,
        ik_solutions=3,
        ik_in_collision=0,
        sampling_time=0.0,
        goal_configurations=(
            GoalConfigurationReport((0.0,) * 7, "+-+"),
            GoalConfigurationReport((0.1,) * 7, "+-+"),
            GoalConfigurationReport((0.2,) * 7, "--+"),
        ),
    )
    found = viz.result_goal_configurations(report)
    assert [label for label, _ in found] == ["+-+", "--+"]
    np.testing.assert_allclose(found[1][1], [0.2] * 7)
    assert viz.result_goal_configurations(None) == []
    with pytest.raises(InvalidValue, match="expected a PlanResult"):
        viz.path_from_result(SimpleNamespace(path=[[0.0] * 7]), None)


def test_public_surface_and_no_bench_import():
    for name in viz.__all__:
        assert getattr(viz, name) is not None
    folder = os.path.dirname(viz.__file__)
    for file in sorted(os.listdir(folder)):
        if not file.endswith(".py"):
            continue
        with open(os.path.join(folder, file), encoding="utf-8") as f:
            tree = ast.parse(f.read())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            assert not any(n.startswith("planner.bench") for n in names), (file, names)


def test_path_from_result_reorders_and_validates(panda):
    names = panda.joint_names
    path = np.arange(14, dtype=float).reshape(2, 7) / 10
    shuffled = {"path": path[:, ::-1].tolist(), "joint_names": names[::-1]}
    np.testing.assert_allclose(viz.path_from_result(shuffled, panda), path)
    assert viz.path_from_result({"path": []}, panda) is None
    assert viz.path_from_result(None, panda) is None
    for bad, match in (
        ({"path": path[:, :3].tolist()}, "expected 7 columns"),
        ({"path": path.tolist(), "joint_names": ["a"] * 7}, "lacks joint"),
        ({"path": [[float("nan")] * 7]}, "non-finite"),
        ({"path": "abc"}, "not a list|expected shape"),
        ({"nopath": 1}, "has no path"),
    ):
        with pytest.raises(InvalidValue, match=match):
            viz.path_from_result(bad, panda)


def test_load_result_file_errors(tmp_path):
    with pytest.raises(ResultFileError, match="file not found"):
        viz.load_result_file(tmp_path / "missing.json")
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ResultFileError, match="not a JSON result file"):
        viz.load_result_file(tmp_path / "bad.json")
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(ResultFileError, match="expected a JSON object"):
        viz.load_result_file(tmp_path / "list.json")


def tiny_db(folder, path: list | None) -> str:
    """A database with only the columns `read_run` reads; the problem id is a scene file."""
    db = str(folder / "tiny.db")
    con = sqlite3.connect(db)
    con.executescript("""
        CREATE TABLE experiments (id INTEGER PRIMARY KEY, name TEXT);
        CREATE TABLE plannerConfigs (id INTEGER PRIMARY KEY, name TEXT);
        CREATE TABLE runs (id INTEGER PRIMARY KEY, experimentid INTEGER, plannerid INTEGER,
                           problem_id TEXT);
        CREATE TABLE runDetails (runid INTEGER PRIMARY KEY, outcome TEXT, joint_names TEXT,
                                 path TEXT);
        INSERT INTO experiments VALUES (1, 'scenes');
        INSERT INTO plannerConfigs VALUES (1, 'geometric_RRTConnect');
    """)
    rel = os.path.relpath(SCENE, str(folder))
    con.execute("INSERT INTO runs VALUES (7, 1, 1, ?)", (rel,))
    con.execute("INSERT INTO runs VALUES (8, 1, 1, ?)", (rel,))
    names = json.dumps([f"panda_joint{i}" for i in range(1, 8)])
    con.execute("INSERT INTO runDetails VALUES (7, 'solved', ?, ?)", (names, json.dumps(path)))
    con.execute("INSERT INTO runDetails VALUES (8, 'timeout', ?, '[]')", (names,))
    con.commit()
    con.close()
    return db


def test_read_run_and_its_errors(tmp_path, planned):
    _, result = planned
    db = tiny_db(tmp_path, result.path.tolist())
    run = read_run(db, 7)
    assert run.problem_set == "scenes" and run.planner == "geometric_RRTConnect"
    assert run.outcome == "solved"
    np.testing.assert_allclose(run.path, result.path)
    assert problem_of_run(db, run).name == "panda_shelf"
    assert read_run(db, 8).path is None
    with pytest.raises(RunNotFound, match=r"no run 99 \(2 runs, ids 7 to 8\)"):
        read_run(db, 99)
    (tmp_path / "text.db").write_text("not a database at all, but long enough to look at")
    with pytest.raises(ResultsDatabaseError, match="not a planner results database"):
        read_run(tmp_path / "text.db", 1)
    sqlite3.connect(tmp_path / "other.db").execute("CREATE TABLE t (x)").connection.close()
    with pytest.raises(ResultsDatabaseError, match="no such table"):
        read_run(tmp_path / "other.db", 1)
    with pytest.raises(ResultsDatabaseError, match="file not found"):
        read_run(tmp_path / "missing.db", 1)


@pytest.fixture
def cli(capsys):
    def run(*argv: str) -> tuple[int, str, str]:
        code = main(list(argv))
        out, err = capsys.readouterr()
        return code, out, err

    return run


def test_view_rejects_bad_input_with_one_line(cli, tmp_path, planned):
    _, result = planned
    db = tiny_db(tmp_path, result.path.tolist())
    (tmp_path / "bad.json").write_text("{oops")
    (tmp_path / "narrow.json").write_text(json.dumps({"path": [[0.0, 1.0]]}))
    cases = [
        (["view", str(tmp_path / "missing.yaml")], "missing.yaml"),
        (["view", SCENE, "--path", str(tmp_path / "bad.json")], "not a JSON result file"),
        (["view", SCENE, "--path", str(tmp_path / "narrow.json")], "expected 7 columns"),
        (["view", SCENE, "--path", str(tmp_path / "nothing.json")], "file not found"),
        (["view", db, "--run", "99"], "no run 99"),
        (["view", db], "give --run ID"),
        (["view", db, "--run", "7", "--path", str(tmp_path / "bad.json")], "--path plays"),
        (["view", SCENE, "--run", "7"], "--run needs a results database"),
        (["view", str(tmp_path / "missing.db"), "--run", "1"], "file not found"),
        (["view", SCENE, "--duration", "-1"], "positive number"),
    ]
    for argv, message in cases:
        code, out, err = cli(*argv)
        assert code == 2, (argv, err)
        assert err.startswith("planner view: error: ") and message in err, (argv, err)
        assert err.count("\n") == 1 and out == "", (argv, err)


def test_view_html_from_a_run_and_plan_html(cli, tmp_path, planned):
    spec, result = planned
    db = tiny_db(tmp_path, result.path.tolist())
    out = tmp_path / "run7.html"
    code, _, err = cli("view", db, "--run", "7", "--html", str(out), "--duration", "3")
    assert code == 0, err
    clips = animation_clips(page_commands(out.read_text()))
    assert len(next(iter(clips.values()))["tracks"][0]["keys"]) == 3 * 30 + 1
    code, _, err = cli("view", db, "--run", "8", "--html", str(tmp_path / "run8.html"))
    assert code == 0 and "returned no path (timeout)" in err
    run8 = page_commands((tmp_path / "run8.html").read_text())
    assert "set_animation" not in [c["type"] for c in run8]
    plan_page = tmp_path / "plan.html"
    code, _, err = cli("plan", SCENE, *BOUNDED_ARGS, "--html", str(plan_page))
    assert code == 0, err
    clips = animation_clips(page_commands(plan_page.read_text()))
    assert len(clips) == spec.robot.visual_model.ngeoms


def test_view_plays_a_run_written_by_planner_bench(cli, tmp_path):
    from planner.bench import expand_sources, load_spec
    from planner.bench.database import ResultsDB
    from planner.bench.experiment import run_tasks
    from planner.bench.problems import ProblemLoader
    from planner.bench.runs import execute_run

    spec_file = tmp_path / "spec.yaml"
    spec_file.write_text(
        textwrap.dedent(f"""\
        name: viz-test
        problems:
          - scenes: {SCENE}
        planners: [RRTConnect]
        seeds: [3]
        time_limit: 5
        simplify_time: 0.3
        """)
    )
    spec = load_spec(str(spec_file))
    sets = expand_sources(spec)
    db = ResultsDB(str(tmp_path / "results.db"), spec, sets)
    (task,) = run_tasks(spec, sets)
    record = execute_run(task, ProblemLoader())
    assert record.solved
    db.add(record)
    db.close()
    con = sqlite3.connect(tmp_path / "results.db")
    (run_id,) = con.execute("SELECT MAX(id) FROM runs").fetchone()
    con.close()
    out = tmp_path / "bench.html"
    code, _, err = cli(
        "view", str(tmp_path / "results.db"), "--run", str(run_id), "--html", str(out)
    )
    assert code == 0, err
    from planner.io.scene import load_scene

    robot = load_scene(SCENE).robot
    clips = animation_clips(page_commands(out.read_text()))
    name = robot.visual_model.geometryObjects[7].name
    last = keys(clips[f"/meshcat/planner/robot/{name}"], ".position")[-1]["value"]
    np.testing.assert_allclose(last, geometry_positions(robot, record.path[-1])[7], atol=1e-6)


def test_attached_bodies_ride_with_the_hand_and_octrees_are_voxels(tmp_path):
    """The carried box is drawn under robot/ and animated; a point-cloud obstacle as points."""
    from planner.io.scene import load_scene, plan_settings
    from planner.planning import plan
    from planner.world import Obstacle, octree_from_points, surface_points

    spec = load_scene(os.path.join(SCENES, "panda_box_carry.yaml"))
    sensed = spec.world.obstacle("box_on_table")
    cloud = octree_from_points(surface_points(sensed, 0.02), 0.02)
    others = tuple(o for o in spec.world.obstacles if o is not sensed)
    world = World((*others, Obstacle("cloud", cloud, np.eye(4))))
    spec.problem = dataclasses.replace(spec.problem, world=world)
    result = plan(spec.problem, bounded(plan_settings(spec)))
    assert result.solved, result.message
    with viz.show(spec.robot, spec, result) as viewer:
        commands = page_commands(viewer.static_html())
    drawn = objects(commands)
    box = drawn["/meshcat/planner/robot/carried_box"]
    assert box["geometries"][0]["type"] == "BoxGeometry"
    assert "/meshcat/planner/robot/carried_box" in animation_clips(commands)
    points = drawn["/meshcat/planner/obstacles/cloud"]
    assert points["object"]["type"] == "Points"
    position = points["geometries"][0]["data"]["attributes"]["position"]["array"]
    assert len(position.data) == 4 * 3 * len(cloud.centres)  # float32 x, y, z per voxel
