"""MotionBenchMaker's Fetch problems, as they come: every one of the 70 loads, none is edited."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings

import pytest

from planner.errors import PlannerWarning
from planner.io.mbm import MbmSuite
from tests.conftest import ROOT

FETCH = os.path.join(ROOT, "..", "shared", "mbm", "fetch")
pytestmark = pytest.mark.skipif(
    not os.path.isfile(os.path.join(FETCH, "fetch.urdf")), reason="../shared/mbm/fetch is absent"
)


def test_every_fetch_problem_loads_with_its_quirks_named():
    suite = MbmSuite(FETCH)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PlannerWarning)
        problems = [suite.problem(f, i) for f in suite.scene_names() for i in suite.indices(f)]
    assert len(problems) == 70
    assert all(p.robot.dof == 8 for p in problems)
    for p in problems:  # values just outside a limit were clamped onto it
        assert p.robot.space.within_limits(p.start) and p.robot.space.within_limits(p.goal.q)
    messages = {str(w.message).split(":")[0] for w in caught}
    assert messages == {"scene robot_state", "request start_state", "start", "goal"}


def test_the_benchmark_script_runs_the_fetch_problems(tmp_path):
    out = tmp_path / "fetch.json"
    proc = subprocess.run(
        [sys.executable, os.path.join(ROOT, "scripts", "bench_mbm.py"), "--mbm", FETCH]
        + ["--scenes", "box_fetch", "table_pick_fetch", "--per-scene", "1", "--time-limit", "2"]
        + ["--quiet", "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert "ALL" in proc.stdout and "ERROR" not in proc.stdout
    assert json.loads(out.read_text())["errors"] == 0


def test_balanced_trees_grow_the_goal_tree_out_of_its_pocket():
    """bookshelf_small 2: the hand between two boards, where no motion of the range is
    free. Alternating, the start tree grows by thousands of states around a goal tree of
    one; balanced, the goal tree gets the extensions and the trees stay alike."""
    import numpy as np

    from planner.collision import make_checker
    from planner.model.reach import point_speed_bounds
    from planner.planning import rrt_connect
    from planner.planning.joint_runners import default_range
    from planner.planning.settings import OMPL_EXPLORATION, Exploration, PlanSettings

    problem = MbmSuite(FETCH).problem("bookshelf_small_fetch", 2)
    checker = make_checker(problem.robot, problem.world, hierarchy=True)
    step = PlanSettings().motion.resolved_planning_step(problem)
    ratio = {}
    for name, exploration in (("alternate", OMPL_EXPLORATION), ("balanced", Exploration())):
        sol = rrt_connect.solve(
            checker,
            problem.start,
            problem.goal.q,
            speed_bounds=point_speed_bounds(problem.robot),
            step=step,
            reach=default_range(problem.robot),
            seed=2,
            deadline=np.inf,
            budget=20_000,
            exploration=exploration,
        )
        ratio[name] = sol.start_tree / sol.goal_tree
    assert ratio["balanced"] <= 3.0 and ratio["alternate"] >= 50.0, ratio
