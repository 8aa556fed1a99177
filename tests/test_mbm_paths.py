"""MBM Panda problems end to end: every returned path passes the independent 0.005 rad re-check."""

from __future__ import annotations

import pytest

from planner.planning import plan
from planner.planning.verify import recheck_path
from tests.conftest import bounded, needs_mbm

FAMILIES = [
    "bookshelf_small_panda",
    "bookshelf_tall_panda",
    "bookshelf_thin_panda",
    "box_panda",
    "cage_panda",
    "table_pick_panda",
    "table_under_pick_panda",
]


@needs_mbm
@pytest.mark.parametrize("family", FAMILIES)
def test_mbm_problem_solved_and_rechecked(mbm_suite, family):
    problem = mbm_suite.problem(family, 2)
    r = plan(problem, bounded(seed=0))
    assert r.solved, r.message
    for path in (r.path, r.raw_path):
        check = recheck_path(problem.robot, problem.world, path, step=0.005, backend="python-fcl")
        assert check.valid, (family, check.pairs)
