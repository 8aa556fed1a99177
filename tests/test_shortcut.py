"""Compiled simplification: certified, shorter, deterministic; its certificate is the kernel's."""

from __future__ import annotations

import os

import numpy as np
import pytest

from planner.collision import CertificateRule, make_checker
from planner.collision import kernels as K
from planner.collision.hierarchy import HierarchySettings
from planner.io.scene import load_scene
from planner.model.reach import point_speed_bounds
from planner.planning import plan
from planner.planning import shortcut as S
from planner.planning.joint_runners import MotionChecks
from planner.planning.motion import path_length
from planner.planning.planners import RRTConnectSettings
from planner.planning.simplify import CompiledChecks
from tests.conftest import SCENES, bounded, needs_mbm

RULE = CertificateRule(1e-4, exact_margin=0.02)
CAP = HierarchySettings().refine_cap


@pytest.fixture(scope="module")
def shelf():
    scene = load_scene(os.path.join(SCENES, "panda_shelf.yaml"))
    checker = make_checker(scene.problem.robot, scene.problem.world, hierarchy=True)
    raw = plan(scene.problem, bounded(seed=3, simplify=False), checker=checker)
    assert raw.solved and len(raw.path) > 2
    return scene.problem, checker, raw


def _simplify(problem, checker, raw, settings=None, seed=0):
    return S.simplify(
        checker,
        raw.path,
        RULE,
        speed_bounds=point_speed_bounds(problem.robot),
        step=raw.planning_step,
        refine_cap=CAP,
        seed=seed,
        settings=settings,
    )


def _kernel(checker, qa, qb, token, max_states=K.NO_STATE_BUDGET, left=None):
    jf, ji, sp, ix, of, ot, og, pr, wf, wb, _, _ = checker.decide_arrays
    return K.certify_motion(
        qa,
        qb - qa,
        checker.motion_weights,
        RULE.tolerance,
        RULE.handoff,
        CAP,
        jf,
        ji,
        sp,
        ix,
        of,
        ot,
        og,
        pr,
        wf,
        wb,
        token,
        RULE.exact_margin,
        max_states,
        K.no_exact_budget() if left is None else left,
    )


def test_a_budgeted_certificate_stops_on_a_prefix_and_never_certifies_more(shelf):
    """The simplifier's budgets: the same states in the same order, cut short, UNDECIDED."""
    from planner.collision import callback

    problem, checker, _ = shelf
    robot = problem.robot
    rng = np.random.default_rng(0)
    seen, stopped = set(), 0
    with callback.registered(checker) as token:
        for _ in range(40):
            qa = robot.space.neutral() + rng.normal(0.0, 0.3, robot.dof)
            qa = np.clip(qa, robot.space.lower, robot.space.upper)
            if not checker.is_valid(qa):
                continue
            qb = np.clip(qa + rng.normal(0.0, 0.6, robot.dof), robot.space.lower, robot.space.upper)
            status, _, T, _ = _kernel(checker, qa, qb, token)
            seen.add(int(status))
            cut, _, Tc, _ = _kernel(checker, qa, qb, token, max_states=4)
            np.testing.assert_array_equal(Tc, T[: len(Tc)])
            if len(T) <= 4:
                assert (cut, len(Tc)) == (status, len(T))
            else:  # a collision at one of the first 4 states would have ended T there
                assert (cut, len(Tc)) == (K.UNDECIDED, 4)
                stopped += 1
            spent = np.zeros(1, dtype=np.int64)  # no exact query left: stop at the first split
            none, _, Tn, _ = _kernel(checker, qa, qb, token, left=spent)
            assert len(Tn) == 2
            assert none == (status if len(T) == 2 else K.UNDECIDED)
    assert seen == {K.FREE, K.COLLIDES} and stopped > 0  # both verdicts, and real stops


def test_every_segment_is_certified_and_the_path_shorter(shelf):
    problem, checker, raw = shelf
    out, report = _simplify(problem, checker, raw)
    assert np.array_equal(out[0], raw.path[0]) and np.array_equal(out[-1], raw.path[-1])
    assert path_length(problem.robot, out) < path_length(problem.robot, raw.path)
    for a, b in zip(out[:-1], out[1:], strict=True):
        assert checker.certify_motion(a, b, RULE).certified
    assert report.certificates >= 1 and report.coarse >= report.certificates


def test_the_same_seed_gives_the_same_path(shelf):
    problem, checker, raw = shelf
    a, _ = _simplify(problem, checker, raw, seed=5)
    b, _ = _simplify(problem, checker, raw, seed=5)
    assert np.array_equal(a, b)


@needs_mbm
def test_a_certificate_out_of_budget_rejects_its_candidate(mbm_suite):
    """Without exact queries or states to spend, candidates are given up, never accepted.

    A box: shortcuts graze its walls, where certificates need midpoints.
    """
    problem = mbm_suite.problem("box_panda", 1)
    checker = make_checker(problem.robot, problem.world, hierarchy=True)
    raw = plan(problem, bounded(seed=0, simplify=False), checker=checker)
    assert raw.solved
    none = S.ShortcutSettings(exact_budget=0, state_budget=0)
    out, report = _simplify(problem, checker, raw, none)
    assert report.given_up > 0
    assert report.certified_states == 2 * report.certificates  # the ends, nothing more
    for a, b in zip(out[:-1], out[1:], strict=True):
        assert checker.certify_motion(a, b, RULE).certified


def test_smoothing_and_patience_are_bounded_by_attempts(shelf):
    problem, checker, raw = shelf
    short = S.ShortcutSettings(max_attempts=5, smoothing_passes=1)
    out, report = _simplify(problem, checker, raw, short)
    assert report.coarse <= len(raw.path) ** 2 + 5 + 2 * len(raw.path) + 10
    for a, b in zip(out[:-1], out[1:], strict=True):
        assert checker.certify_motion(a, b, RULE).certified


def test_bad_settings_name_the_knob():
    with pytest.raises(ValueError, match="patience"):
        S.ShortcutSettings(patience=-1)
    with pytest.raises(ValueError, match="min_gain"):
        S.ShortcutSettings(min_gain=float("nan"))


def test_compiled_only_with_the_compiled_tier(shelf):
    """The sphere hierarchy simplifies compiled; the exact check alone stays in Python."""
    problem, checker, _ = shelf
    settings = bounded()
    rrt = RRTConnectSettings()
    assert CompiledChecks.of(MotionChecks(problem, settings, checker, rrt)) is not None
    exact = make_checker(problem.robot, problem.world, hierarchy=False)
    assert CompiledChecks.of(MotionChecks(problem, settings, exact, rrt)) is None
    r = plan(problem, bounded(seed=2), checker=exact)  # the Python simplification
    assert r.solved and r.path_length <= r.raw_path_length + 1e-9
