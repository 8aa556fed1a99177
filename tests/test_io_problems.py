"""One reader of problems: the registry of input formats, and a format added by one entry."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from planner.cli import main
from planner.errors import InvalidValue
from planner.io.problems import (
    FORMATS,
    LoadedProblem,
    Overrides,
    ProblemFormat,
    ProblemInput,
    read_problem,
    register_format,
)
from planner.model.robot import Robot
from planner.planning import PlanSettings, Problem
from planner.world import World
from tests.conftest import MBM, SCENES, needs_mbm

SHELF = os.path.join(SCENES, "panda_shelf.yaml")


def _read_toy(source: ProblemInput, overrides: Overrides) -> LoadedProblem:
    """A .toy file: JSON with an example-robot-data robot, a start and a joint goal."""
    with open(source.scene, encoding="utf-8") as f:
        d = json.load(f)
    robot = Robot.from_name(d["robot"])
    problem = Problem(robot, World(), np.array(d["start"]), np.array(d["goal"]), name="toy")
    seed = 0 if overrides.seed is None else overrides.seed
    return LoadedProblem(problem, PlanSettings(seed=seed, check_budget=50_000))


TOY = ProblemFormat(
    "toy", lambda s: bool(s.scene) and s.scene.endswith(".toy"), _read_toy, "a .toy file"
)


@pytest.fixture
def toy_format():
    register_format(TOY)
    try:
        yield TOY
    finally:
        FORMATS.remove(TOY)


def test_a_new_input_format_is_one_registry_entry(toy_format, tmp_path, capsys):
    panda = Robot.from_name("panda")
    start, goal = panda.space.neutral(), panda.space.neutral() + 0.3
    f = tmp_path / "reach.toy"
    f.write_text(json.dumps({"robot": "panda", "start": start.tolist(), "goal": goal.tolist()}))
    out = tmp_path / "r.json"
    assert main(["plan", str(f), "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["solved"] and d["problem"] == "toy"
    np.testing.assert_allclose(d["path"][-1], goal)
    assert read_problem(str(f)).format == "toy"


def test_each_input_is_read_by_its_format():
    assert read_problem(SHELF).format == "scene"
    with pytest.raises(InvalidValue, match="need SCENE"):
        read_problem(ProblemInput(request="r.yaml"))
    with pytest.raises(InvalidValue, match="unknown 'nope'"):
        read_problem(SHELF, format="nope")
    with pytest.raises(InvalidValue, match="registered already"):
        register_format(FORMATS[0])


@needs_mbm
def test_moveit_inputs_with_and_without_a_request():
    folder = os.path.join(MBM, "problems", "box_panda")
    urdf, srdf = os.path.join(MBM, "panda.urdf"), os.path.join(MBM, "panda.srdf")
    scene = f"{folder}/scene0001.yaml"
    full = read_problem(
        ProblemInput(scene=scene, request=f"{folder}/request0001.yaml", urdf=urdf, srdf=srdf)
    )
    assert full.format == "moveit" and full.has_goal
    alone = read_problem(ProblemInput(scene=scene, urdf=urdf, srdf=srdf, group="panda_arm"))
    assert alone.format == "moveit-scene" and not alone.has_goal
    assert len(alone.problem.world.obstacles) == len(full.problem.world.obstacles)
    by_folder = read_problem(
        ProblemInput(scene=scene, request=f"{folder}/request0001.yaml", mbm_root=MBM)
    )
    np.testing.assert_array_equal(by_folder.problem.start, full.problem.start)
