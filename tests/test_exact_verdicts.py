"""The exact check's verdict on a state is the state's alone: no GJK guess carried between queries.

Sliding contact of Baxter's right finger tip (a cylinder) on a shelf board: states just
past the contact, found by bisection of the pair's distance along random motions. With
coal's cached GJK guess (which Pinocchio enables) such states read free or colliding
depending on the state asked before them, and penetrations below GJK's tolerance read
free; the checker starts every query from the default guess, with `GJK_SECURITY`.
"""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin
import pytest

from planner.collision import CoalChecker, body_pairs
from planner.collision.coal_backend import GJK_SECURITY
from planner.io.scene import load_scene
from tests.conftest import SCENES

PAIR = ("r_gripper_r_finger_tip", "board_mid")
SAMPLES = 20_000  # random states searched for near-contact ones (bounded work)
CONTACTS = 12


@pytest.fixture(scope="module")
def baxter():
    """(robot, the checker of the one pair, the scene's start)."""
    spec = load_scene(os.path.join(SCENES, "baxter_shelf.yaml"))
    pair = [p for p in body_pairs(spec.robot, spec.world) if p.names == PAIR]
    return spec.robot, CoalChecker(spec.robot, spec.world, pairs=pair), spec.problem.start


def _contacts(robot, checker: CoalChecker, start: np.ndarray):
    """(q, d, t, slope): the pair touches at q + t d; its distance falls by `slope` per unit t.

    The right arm moves, the left stays at `start`.
    """
    k = 0
    gm = checker.geometry_model
    gd = pin.GeometryData(gm)  # Pinocchio's own requests: the reference is only the sign
    data = robot.model.createData()

    def dist(q):
        pin.updateGeometryPlacements(robot.model, data, gm, gd, robot.space.q_pin(q))
        return pin.computeDistance(gm, gd, k).min_distance

    rng = np.random.default_rng(0)
    lo = np.array([j.lower for j in robot.joints])
    hi = np.array([j.upper for j in robot.joints])
    right = np.array([j.name.startswith("right") for j in robot.joints])
    found = []
    for _ in range(SAMPLES):
        q = np.where(right, rng.uniform(lo, hi), start)
        if not 0.0 <= dist(q) <= 0.05:
            continue
        d = np.where(right, rng.normal(size=robot.dof), 0.0)
        d *= 0.2 / np.linalg.norm(d)
        if dist(q + d) >= 0.0:
            continue
        a, b = 0.0, 1.0
        for _ in range(50):
            m = 0.5 * (a + b)
            a, b = (m, b) if dist(q + m * d) >= 0.0 else (a, m)
        h = 1e-4
        slope = (dist(q + (a - h) * d) - dist(q + (a + h) * d)) / (2 * h)
        found.append((q, d, b, slope))
        if len(found) == CONTACTS:
            break
    assert len(found) == CONTACTS, "too few near-contact states found"
    return found


@pytest.fixture(scope="module")
def contacts(baxter):
    return _contacts(*baxter)


def _at(contact, depth):
    """The state where the pair has moved `depth` [m] past the contact (< 0: short of it)."""
    q, d, t, slope = contact
    return q + (t + depth / slope) * d


def _verdicts(checker: CoalChecker, q: np.ndarray) -> tuple[bool, ...]:
    """The pair's verdict at q by every exact-level query of the checker."""
    one = np.zeros(1, dtype=np.int64)
    return (
        checker.is_valid(q),
        not checker.colliding_pairs(q),
        checker.pairs_valid(q, one),
        checker.is_valid_with_margins(q, np.zeros(1), exact=True),
    )


def test_a_states_verdict_does_not_depend_on_the_query_before_it(baxter, contacts):
    checker = baxter[1]
    for c in contacts:
        for depth in (1e-8, 1e-7, 3e-7, 1e-6):
            x = _at(c, depth)
            verdicts = set()
            for before in (_at(c, -0.01), _at(c, 0.01), c[0]):  # free, deep, far
                _verdicts(checker, before)
                verdicts.add(_verdicts(checker, x))
            assert len(verdicts) == 1, f"verdict depends on the previous query at depth {depth}"


def test_penetrations_below_gjks_tolerance_collide(baxter, contacts):
    checker = baxter[1]
    for c in contacts:
        _verdicts(checker, _at(c, -0.01))  # a free neighbour asked first, as in a sliding motion
        for depth in (1e-7, 3e-7, 1e-6, 1e-5):
            assert not any(_verdicts(checker, _at(c, depth))), f"{depth:g} m deep reads free"
        # the security margin errs towards collision by GJK's own error only
        assert all(_verdicts(checker, _at(c, -3.0 * GJK_SECURITY)))
