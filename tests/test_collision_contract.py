"""The collision contract: a new backend written against the tiers plans, and consumers ask
for tiers by type only.

The backends here are real: coal's exact pair distances (every pair, every state) and
coal's state check, wrapped in classes that offer only what the contract asks for.
"""

from __future__ import annotations

import os
import pathlib
import re

import numpy as np
import pytest

from planner.collision import (
    CertificateRule,
    CoalChecker,
    CollisionChecker,
    CompiledDecisions,
    FclChecker,
    HierarchicalChecker,
    MotionCertification,
    PairClearance,
    make_checker,
)
from planner.errors import InvalidValue
from planner.io.scene import load_scene
from planner.planning import PlanSettings, plan, recheck_path
from planner.planning.problem import Problem
from tests.conftest import SCENES

PACKAGE = pathlib.Path(__file__).resolve().parent.parent / "planner"


class StateOnly(CollisionChecker):
    """A backend that answers state validity only (coal underneath)."""

    backend = "state-only"

    def __init__(self, robot, world):
        super().__init__(robot, world)
        self._coal = CoalChecker(robot, world, pairs=self.pairs)

    def is_valid(self, q):
        self.checks += 1
        return self._coal.is_valid(q)

    def colliding_pairs(self, q):
        return self._coal.colliding_pairs(q)


class ExactDistances(StateOnly, PairClearance):
    """Pair clearance from exact distances of every pair: certified motion comes with it."""

    backend = "exact-distances"

    def _distances(self, q):
        return self._coal.pairs_distance_bounds(q, np.arange(len(self.pairs)), exact=True)

    def is_valid_with_margins(self, q, margins, *, exact=False):
        return bool(np.all(self._distances(q) >= margins))

    def clearances(self, q, need, c, *, finish, decide, exact_margin):
        self.checks += 1
        d = self._distances(q)
        if decide and np.any(d <= 0.0) and not self._coal.is_valid(q):
            return False
        asked = need >= 0.0
        c[asked] = np.maximum(d[asked], 0.0)
        return True

    def clearance(self, q):
        return float(self._distances(q).min())


@pytest.fixture(scope="module")
def shelf():
    return load_scene(os.path.join(SCENES, "panda_shelf.yaml"))


def test_the_backends_declare_their_tiers():
    assert issubclass(HierarchicalChecker, PairClearance)
    assert issubclass(HierarchicalChecker, CompiledDecisions)
    assert issubclass(CoalChecker, PairClearance) and not issubclass(CoalChecker, CompiledDecisions)
    assert not issubclass(FclChecker, MotionCertification)
    assert issubclass(PairClearance, MotionCertification)


def test_a_new_backend_with_pair_clearance_plans_certified_paths(shelf):
    backend = ExactDistances(shelf.robot, shelf.world)
    settings = PlanSettings(seed=2, time_limit=float("inf"), check_budget=200_000)
    result = plan(shelf.problem, settings, checker=backend)
    assert result.solved and result.certified
    assert result.verify_step == settings.motion.certify_tolerance
    assert recheck_path(shelf.robot, shelf.world, result.path, step=0.003).valid
    # its certificate is the rule of `certificate.advance`, as coal's and the hierarchy's are
    rule = CertificateRule(1e-4)
    p = shelf.problem
    straight = backend.certify_motion(p.start, p.goal.q, rule)
    assert straight.collides and not make_checker(shelf.robot, shelf.world).is_valid(straight.state)


def test_a_backend_without_certified_motion_falls_back_to_discrete_checks(shelf):
    backend = StateOnly(shelf.robot, shelf.world)
    settings = PlanSettings(seed=2, time_limit=float("inf"), check_budget=200_000)
    result = plan(shelf.problem, settings, checker=backend)
    assert result.solved and not result.certified
    assert result.verify_step == settings.motion.verify_step
    assert recheck_path(shelf.robot, shelf.world, result.path, step=0.003).valid


def test_constrained_planning_names_the_tier_a_backend_lacks(shelf):
    glass = load_scene(os.path.join(SCENES, "panda_glass_upright.yaml"))
    backend = StateOnly(glass.robot, glass.world)
    with pytest.raises(InvalidValue, match="needs pair clearances.*state-only"):
        plan(glass.problem, PlanSettings(check_budget=1000), checker=backend)
    assert isinstance(glass.problem, Problem)


# consumers of checkers: planning, trajectories, benchmarks
CONSUMERS = ("planning", "trajectory", "bench")
CONCRETE = r"(HierarchicalChecker|CoalChecker|FclChecker)"


@pytest.mark.parametrize("folder", CONSUMERS)
def test_consumers_ask_for_tiers_by_type_only(folder):
    found = []
    for p in sorted((PACKAGE / folder).rglob("*.py")):
        for i, line in enumerate(p.read_text().splitlines(), 1):
            if re.search(r"\bhasattr\(\s*checker|getattr\(\s*(self\.)?checker", line) or re.search(
                rf"isinstance\([^)]*,\s*\(?[^)]*{CONCRETE}", line
            ):
                found.append(f"{p.relative_to(PACKAGE)}:{i}: {line.strip()}")
    assert not found, "\n".join(found)
