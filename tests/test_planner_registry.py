"""The planner registry: a planner is one entry, and plans from Python and the CLI.

The toy planner here tries the straight motion, then paths through one random
configuration: it uses the registry's runner protocol and the request's own motion
checks, nothing else.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass

import numpy as np
import pytest

from planner.cli import main
from planner.errors import InvalidValue
from planner.io.scene import load_scene
from planner.planning import PlanSettings, plan, recheck_path
from planner.planning.joint_runners import SolveJob, certify_segments
from planner.planning.planners import (
    PLANNERS,
    PlannerSettings,
    PlannerSpec,
    RRTConnectSettings,
    register_planner,
)
from tests.conftest import SCENES

SHELF = os.path.join(SCENES, "panda_shelf.yaml")


@dataclass(frozen=True)
class ViaPointSettings(PlannerSettings):
    """How many random intermediate configurations to try."""

    attempts: int = 3000


class ViaPoint:
    """Start to goal straight, else through one random configuration (both motions checked)."""

    def solve(self, job: SolveJob):
        p, checks = job.problem, job.checks
        start, goal = p.start, p.goal.q
        if checks.coarse.check(start, goal):
            return np.array([start, goal])
        rng = np.random.default_rng(job.settings.seed)
        for _ in range(job.planner_settings.attempts):
            q = p.robot.space.random_configuration(rng)
            if job.checker.is_valid(q) and checks.coarse.check(start, q):
                if checks.coarse.check(q, goal):
                    return np.array([start, q, goal])
        return None

    def certify(self, job: SolveJob, raw):
        return certify_segments(job, raw)


@pytest.fixture
def via_point():
    spec = register_planner(PlannerSpec("ViaPoint", ViaPoint(), ViaPointSettings, False))
    try:
        yield spec
    finally:
        del PLANNERS[spec.name]


def test_a_planner_is_one_registry_entry(via_point):
    shelf = load_scene(SHELF)
    result = plan(shelf.problem, PlanSettings(planner="ViaPoint", seed=4))
    assert result.solved and result.certified and result.planner == "ViaPoint"
    assert len(result.raw_path) >= 3  # the straight motion hits the shelf
    assert recheck_path(shelf.robot, shelf.world, result.path, step=0.005).valid


def test_the_cli_plans_with_a_registered_planner(via_point, tmp_path):
    out = tmp_path / "r.json"
    assert main(["plan", SHELF, "--planner", "ViaPoint", "--seed", "4", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["planner"] == "ViaPoint"


def test_settings_must_be_the_planners_own(via_point):
    with pytest.raises(InvalidValue, match="settings must be ViaPointSettings"):
        PlanSettings(planner="ViaPoint", planner_settings=RRTConnectSettings())
    with pytest.raises(InvalidValue, match="registered already"):
        register_planner(via_point)
