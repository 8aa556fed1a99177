"""IK families: valid solutions, genuine self-motion arcs, families that self-motion cannot join."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from planner.errors import InvalidValue
from planner.kinematics.families import FamilyIndex, FamilySampler, FamilySettings, ik_families
from planner.kinematics.ik import IkSettings, as_target
from planner.kinematics.kinematics import Kinematics
from planner.kinematics.nullspace import limit_margin
from planner.model.spatial import pose_from_xyz_rpy
from planner.world.shapes import Sphere
from planner.world.world import Obstacle, World

FLANGE = "panda_link8"
# one IK attempt per seed, ended by its iteration count, not by the clock
UNTIMED = IkSettings(restarts=False, time_budget=60.0)
SETTINGS = FamilySettings(samples=16, seed=3, ik=UNTIMED)


@pytest.fixture(scope="module")
def sampled(panda):
    rng = np.random.default_rng(42)
    sampler = FamilySampler(panda, FLANGE, SETTINGS)
    out = []
    for _ in range(3):
        T = Kinematics(panda).frame_placement(panda.space.random_configuration(rng), FLANGE)
        out.append((T, sampler.sample(T)))
    return sampler, out


def test_every_solution_is_on_target_and_within_limits(panda, sampled):
    sampler, results = sampled
    tol = SETTINGS.ik.tolerance
    for T, res in results:
        assert res.solved and res.solutions >= len(res.families)
        for f in res.families:
            for q in [f.representative, *f.members, *f.arc]:
                assert panda.space.within_limits(q, tol=0.0)
                assert np.linalg.norm(sampler.solver.error(q, T)) <= tol


def test_at_least_two_families_for_the_median_target(panda, sampled):
    _, results = sampled
    assert np.median([len(res.families) for _, res in results]) >= 2


def test_families_are_not_joined_by_self_motion(panda, sampled):
    """A finer, independent trace from each representative never reaches another family."""
    _, results = sampled
    fine = FamilySampler(panda, FLANGE, replace(SETTINGS, trace_step=SETTINGS.trace_step / 2))
    for T, res in results:
        for a in res.families:
            arc, _, ends = fine.trace(a.representative, T)
            for b in res.families:
                if b.id == a.id:
                    continue
                gaps = [
                    np.linalg.norm(panda.space.difference(arc, m[None, :]), axis=1).min()
                    for m in b.members
                ]
                assert min(gaps) > SETTINGS.join_distance
                assert not fine.walk(a.representative, b.representative, T)
            # a genuine self-motion: it stops only at limits or singularities, or closes
            assert set(ends) <= {"limit", "singular", "closed"}


def test_members_of_a_family_are_joined_by_self_motion(panda, sampled):
    sampler, results = sampled
    for T, res in results:
        for f in res.families:
            for m in f.members:
                k = int(np.argmin(np.linalg.norm(f.arc - m, axis=1)))
                assert np.linalg.norm(f.arc[k] - m) < SETTINGS.join_distance * 3
                assert sampler.walk(f.arc[k], m, T)


def test_shoulder_sign_is_constant_on_a_panda_family(panda, sampled):
    """Crossing q2 = 0 aligns axes 1 and 3 of the Panda: the sign labels a branch."""
    _, results = sampled
    for _, res in results:
        for f in res.families:
            assert len(set(np.sign(f.arc[:, 1]))) == 1
            assert f.signature[0] == int(np.sign(f.representative[1]))
            lo, hi = f.redundancy_range
            assert lo <= f.representative[-1] <= hi


def test_representatives_are_pushed_away_from_limits(panda, sampled):
    _, results = sampled
    for _, res in results:
        for f in res.families:
            best_on_arc = max(limit_margin(panda, q) for q in f.arc)
            assert limit_margin(panda, f.representative) >= best_on_arc - 1e-12


def test_clearance_push_with_obstacles(panda):
    q = np.array([0.3, 0.4, 0.2, -1.9, 0.1, 2.1, 0.6])
    T = Kinematics(panda).frame_placement(q, FLANGE)
    elbow = Kinematics(panda).frame_pose(q, "panda_link4")[:3, 3]
    world = World(
        (Obstacle("ball", Sphere(0.06), pose_from_xyz_rpy(elbow + [0.0, 0.15, 0.0], [0, 0, 0])),)
    )
    sampler = FamilySampler(
        panda, FLANGE, FamilySettings(samples=8, seed=1, ik=UNTIMED), world=world
    )
    res = sampler.sample(T)
    assert res.solved
    from planner.collision.distance import ClearanceQuery

    query = ClearanceQuery(panda, world)
    free = 0
    for f in res.families:
        assert np.linalg.norm(sampler.solver.error(f.representative, T)) <= 1e-5
        assert panda.space.within_limits(f.representative)
        # limit margin plus clearance: the best point of the arc, or better after the push
        assert sampler.score(f.representative) >= max(sampler.score(q) for q in f.arc) - 1e-12
        free += query.nearest(f.representative).distance > 0.0
    assert free >= 1


def test_more_redundancy_uses_null_space_walks(panda):
    settings = FamilySettings(samples=6, seed=2, ik=replace(UNTIMED, position_only=True))
    sampler = FamilySampler(panda, FLANGE, settings)
    assert sampler.redundancy == 4
    p = Kinematics(panda).frame_pose(panda.space.neutral(), FLANGE)[:3, 3]
    res = sampler.sample(p)
    assert res.solved
    for f in res.families:
        assert (
            np.linalg.norm(Kinematics(panda).frame_pose(f.representative, FLANGE)[:3, 3] - p)
            <= 1e-5
        )
    with pytest.raises(InvalidValue):
        sampler.trace(res.families[0].representative, p)


def test_same_seed_same_families(panda):
    T = Kinematics(panda).frame_placement(np.array([0.2, 0.3, -0.4, -2.0, 0.3, 1.9, 0.4]), FLANGE)
    a = ik_families(panda, T, FLANGE, FamilySettings(samples=6, seed=9, push=False, ik=UNTIMED))
    b = ik_families(panda, T, FLANGE, FamilySettings(samples=6, seed=9, push=False, ik=UNTIMED))
    np.testing.assert_array_equal(a.representatives(), b.representatives())


def test_bad_settings_raise():
    with pytest.raises(InvalidValue):
        FamilySettings(samples=0)
    with pytest.raises(InvalidValue):
        FamilySettings(trace_step=0.0)


def test_a_lazy_index_gives_the_same_labels_and_traces_only_when_asked(panda):
    rng = np.random.default_rng(11)
    T = as_target(
        Kinematics(panda).frame_pose(panda.space.random_configuration(rng), FLANGE),
        position_only=False,
    )
    fs = FamilySampler(panda, FLANGE, FamilySettings(samples=1, push=False))
    solutions = []
    while len(solutions) < 6:
        res = fs.solver.solve(T, panda.space.random_configuration(rng))
        if res.solved and panda.space.within_limits(res.q, tol=0.0):
            solutions.append(res.q)
    eager, lazy = FamilyIndex(fs, T), FamilyIndex(fs, T, lazy=True)
    assert lazy.assign(solutions[0]) == 0 and not lazy.arcs[0].traced  # nothing traced yet
    assert eager.assign(solutions[0]) == 0 and eager.arcs[0].traced
    labels = [eager.assign(q) for q in solutions[1:]]
    assert [lazy.assign(q) for q in solutions[1:]] == labels
    for a, b in zip(eager.arcs, lazy.traced(), strict=True):
        np.testing.assert_array_equal(a.arc, b.arc)
        assert a.closed == b.closed and a.ends == b.ends
