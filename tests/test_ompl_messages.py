"""OMPL's messages during a constrained plan: collected, explained once, OMPL's output restored."""

from __future__ import annotations

import warnings

import numpy as np
import ompl.util as ou

from planner.collision import make_checker
from planner.constraints import OrientationConstraint
from planner.errors import PlannerWarning
from planner.kinematics.kinematics import Kinematics
from planner.planning import plan
from planner.planning.manifold import Manifold, Projector
from planner.planning.ompl.messages import OmplLog, explain, parse_log
from planner.planning.problem import Problem
from planner.planning.settings import ConstrainedSettings, PlanSettings
from planner.world.world import World

SAMPLER = (
    "ompl::base::AtlasStateSpace::sampleUniform(): "
    "Took too long; returning center of a random chart."
)


def test_parse_counts_distinct_messages_and_drops_source_lines():
    text = (
        f"Warning: {SAMPLER}\n         at line 86 in AtlasStateSpace.cpp\n"
        f"Warning: {SAMPLER}\n         at line 86 in AtlasStateSpace.cpp\n"
        "Info:    RRTConnect: Starting planning with 1 states\n"
        "Error:   something else\n         at line 3 in x.cpp\n"
    )
    messages = parse_log(text)
    assert [(m.level, m.count) for m in messages] == [("Warning", 2), ("Info", 1), ("Error", 1)]
    assert messages[0].text == SAMPLER
    note = explain(messages, space="Atlas", rho=1.4, delta=0.5, tolerance=5e-4)
    assert note is not None and "\n" not in note
    assert "2 times" in note and "atlas_rho" in note and "0.7" in note  # cause and change
    assert "'something else'" in note  # unknown errors are quoted
    info = messages[1:2]
    assert explain(info, space="Atlas", rho=1.4, delta=0.5, tolerance=5e-4) is None


def test_the_log_collects_while_active_and_hands_output_back(capfd):
    rng = ou.RNG()
    rng.uniform01()  # a later setSeed logs an error
    before = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_WARN)
    try:
        with OmplLog() as log:
            ou.RNG.setSeed(7)
        assert [m.level for m in log.problems()] == ["Error"]
        assert "Random number generation" not in capfd.readouterr().err
        ou.RNG.setSeed(7)  # after the block, OMPL prints again
        assert "Random number generation" in capfd.readouterr().err
    finally:
        ou.setLogLevel(before)


def test_a_failing_chart_sampler_gives_one_warning_with_cause_and_change(panda, capfd):
    """A tolerance no Newton step reaches: OMPL's chart sampler gives up on every sample.

    Nothing gets planned, so no check budget ends the solve: a short time limit does (the
    test asks only that the sampler failed at least once, on any machine).
    """
    start = np.array([-0.5, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])
    R = Kinematics(panda).frame_pose(start, "panda_hand")[:3, :3]
    hold = OrientationConstraint(panda, "panda_hand", R, name="hold")
    goal = np.array([0.9, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])
    assert Projector(Manifold(panda, hold, slack=False)).newton(goal)
    problem = Problem(panda, World(()), start, goal, constraints=[hold])
    cset = ConstrainedSettings(space="Atlas", planning_tolerance=1e-300, projection="plain")
    settings = PlanSettings(time_limit=0.3, simplify_time=0.1, constrained=cset)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = plan(problem, settings, checker=make_checker(panda, World(())))
    assert not r.solved
    notes = [w for w in caught if issubclass(w.category, PlannerWarning)]
    assert len(notes) == 1, [str(w.message) for w in caught]
    note = str(notes[0].message)
    assert "\n" not in note and "space Atlas" in note
    assert "sampleUniform()" in note and "planning_tolerance" in note and "atlas_rho" in note
    assert "Took too long" not in capfd.readouterr().err  # OMPL's own lines stayed out
