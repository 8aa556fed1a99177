"""Settings at their bounds: huge seeds and time limits, and what a MoveIt request asks for."""

from __future__ import annotations

import dataclasses
import os
import warnings

import numpy as np
import pytest

from planner.errors import InvalidValue, PlannerWarning
from planner.io.moveit import (
    planner_from_id,
    read_motion_plan_request,
    request_settings,
)
from planner.io.scene import load_scene
from planner.planning import PlanSettings, plan
from planner.planning.ompl import seed as seed_module
from planner.planning.ompl.seed import OMPL_SEED_STREAMS, seed_ompl
from planner.planning.planners import RRTConnectSettings
from planner.planning.settings import MAX_SEED, MAX_TIME_LIMIT, Exploration
from tests.conftest import MBM, SCENES, bounded, needs_mbm

SHELF = os.path.join(SCENES, "panda_shelf.yaml")


class _CountingRng:
    """Stands in for `ompl.util.RNG` in `seed_ompl`: counts the draws of OMPL's seed generator."""

    def __init__(self, real):
        self.real = real
        self.draws = 0

    def __call__(self):
        self.draws += 1
        return self.real()

    def setSeed(self, seed: int) -> None:  # noqa: N802 - OMPL's name
        self.real.setSeed(seed)


class _OmplUtil:
    def __init__(self, real, rng):
        self._real = real
        self.RNG = rng

    def __getattr__(self, name):
        return getattr(self._real, name)


def test_a_big_seed_costs_a_bounded_number_of_draws(monkeypatch):
    rng = _CountingRng(seed_module.ou.RNG)
    monkeypatch.setattr(seed_module, "ou", _OmplUtil(seed_module.ou, rng))
    seed_ompl(10**23)  # one draw per unit of seed would never end
    assert rng.draws == 10**23 % OMPL_SEED_STREAMS < OMPL_SEED_STREAMS


def test_big_seeds_are_reproducible_and_keep_their_numpy_streams():
    spec = load_scene(SHELF)
    big = MAX_SEED
    a = plan(spec.problem, bounded(seed=big, checks=20_000))
    b = plan(spec.problem, bounded(seed=big, checks=20_000))
    assert a.solved and np.array_equal(a.path, b.path)
    assert PlanSettings(seed=big).seed == big  # the full seed, for numpy's generators


@pytest.mark.parametrize("seed", [MAX_SEED + 1, 99999999999999999999, -1, 1.5, True])
def test_seeds_that_a_database_cannot_store_are_refused(seed):
    with pytest.raises(InvalidValue, match="seed"):
        PlanSettings(seed=seed)


# A one-joint arm whose way from start to goal a wall blocks: no path exists, so only the
# check budget ends the search.
BLOCKED = """\
robot:
  name: stick
  dh:
    link_radius: 0.03
    joints: [{a: 0.0, lower: -1.0, upper: 1.0}, {a: 0.5, type: fixed}]
obstacles: [{name: wall, box: [0.1, 0.1, 0.4], pose: {xyz: [0.35, 0.0, 0.0]}}]
start: [-0.8]
goal: [0.8]
"""


def test_a_huge_time_limit_plans_that_long(tmp_path):
    """1e10 s overflows OMPL's clock, which then stops at once: the limit is capped."""
    path = tmp_path / "blocked.yaml"
    path.write_text(BLOCKED)
    problem = load_scene(path).problem
    with pytest.warns(PlannerWarning, match="time_limit 1e\\+10 s is capped at 1e\\+09 s"):
        settings = PlanSettings(time_limit=1e10, check_budget=300)
    assert settings.time_limit == MAX_TIME_LIMIT
    result = plan(problem, settings)
    assert result.message == "no path found within 300 collision checks"
    assert result.validity_checks >= 300  # it searched until the budget, not for no time


def test_an_infinite_time_limit_means_until_found_without_a_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlannerWarning)
        settings = PlanSettings(time_limit=float("inf"))
    assert settings.time_limit == MAX_TIME_LIMIT
    result = plan(load_scene(SHELF).problem, dataclasses.replace(settings, check_budget=50_000))
    assert result.solved


@pytest.mark.parametrize("value", [0, -1, float("nan"), "ten", None, True])
def test_bad_time_limits_are_refused(value):
    with pytest.raises(InvalidValue, match="time_limit: expected a positive number of seconds"):
        PlanSettings(time_limit=value)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"tree_ratio": -1.0}, "tree_ratio': must be >= 0 and finite"),
        ({"tree_ratio": float("inf")}, "tree_ratio': must be >= 0 and finite"),
        ({"tree_ratio": True}, "tree_ratio': must be >= 0 and finite"),
        ({"direct": "yes"}, "direct': expected true or false"),
        ({"grow_connect": 1}, "grow_connect': expected true or false"),
    ],
)
def test_bad_exploration_settings_are_refused(kwargs, message):
    with pytest.raises(InvalidValue, match=message):
        Exploration(**kwargs)
    with pytest.raises(InvalidValue, match="exploration': expected an Exploration"):
        RRTConnectSettings(exploration={"tree_ratio": 1.0})


@pytest.mark.parametrize(
    "planner_id, planner",
    [
        ("RRTConnect", "RRTConnect"),
        ("BKPIECEGood", "BKPIECE1"),
        ("BKPIECE_BOOKSHELF_SMALL", "BKPIECE1"),
        ("RRTConnectkConfigDefault", "RRTConnect"),
        ("panda_arm[RRTstarkConfigDefault]", "RRTstar"),
        ("geometric::PRMstar", "PRMstar"),
        ("LBKPIECE", "LBKPIECE1"),
        ("RRTsharp", None),  # RRT# is not RRT
        ("CHOMP", None),
    ],
)
def test_planner_ids(planner_id, planner):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PlannerWarning)
        assert planner_from_id(planner_id) == planner
    exact = planner_id in ("RRTConnect", "geometric::PRMstar") or planner is None
    assert len(caught) == (0 if exact else 1)


@needs_mbm
def test_a_request_gives_its_time_limit_and_planner_and_names_what_is_ignored():
    request = read_motion_plan_request(
        os.path.join(MBM, "problems", "box_panda", "request0001.yaml")
    )
    assert (request.allowed_planning_time, request.planner_id) == (60, "BKPIECEGood")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PlannerWarning)
        settings = request_settings(request)
    assert (settings.time_limit, settings.planner) == (60, "BKPIECE1")
    messages = [str(w.message) for w in caught]
    assert messages[0].startswith("planner_id 'BKPIECEGood': planning with BKPIECE1")
    assert messages[1] == (
        "motion plan request: ignoring num_planning_attempts 2 (one attempt is made)"
    )
    assert len(messages) == 2  # the scaling factors are 0 (MoveIt's default): nothing to say
    with pytest.warns(PlannerWarning, match="num_planning_attempts"):
        given = request_settings(request, planner="RRTConnect", time_limit=2.5, seed=4)
    assert (given.planner, given.time_limit, given.seed) == ("RRTConnect", 2.5, 4)


@needs_mbm
def test_scaling_factors_are_reported_unless_a_trajectory_uses_them():
    request = read_motion_plan_request(
        os.path.join(MBM, "problems", "box_panda", "request0001.yaml")
    )
    request = dataclasses.replace(request, max_velocity_scaling_factor=0.5, num_planning_attempts=1)
    with pytest.warns(PlannerWarning, match="ignoring max_velocity_scaling_factor 0.5"):
        request_settings(request, planner="RRTConnect")
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlannerWarning)
        request_settings(request, planner="RRTConnect", timed=True)
