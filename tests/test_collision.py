"""Collision checking: the two backends agree, pairs are named, allowed pairs and margins work."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from planner.collision import BackendNotFound, body_pairs, make_checker
from planner.kinematics.kinematics import Kinematics
from planner.model.spatial import pose_from_xyz_rpy
from planner.world.shapes import Box, Sphere
from planner.world.world import Obstacle, World
from tests.conftest import needs_mbm


def _box_world(*extra):
    table = Obstacle("table", Box((1.0, 1.0, 0.04)), pose_from_xyz_rpy([0.3, 0, -0.03], [0, 0, 0]))
    block = Obstacle("block", Box((0.2, 0.3, 0.4)), pose_from_xyz_rpy([0.5, 0.1, 0.2], [0, 0, 0.3]))
    return World((table, block) + tuple(extra))


@needs_mbm
def test_backends_agree_on_2100_random_states_of_the_mbm_scenes(mbm_suite):
    rng = np.random.default_rng(7)
    disagree, colliding, total = 0, 0, 0
    for family in mbm_suite.scene_names():
        problem = mbm_suite.problem(family, 1)
        coal_chk = make_checker(problem.robot, problem.world, "coal")
        fcl_chk = make_checker(problem.robot, problem.world, "python-fcl")
        for _ in range(300):
            q = problem.robot.space.random_configuration(rng)
            a, b = coal_chk.is_valid(q), fcl_chk.is_valid(q)
            disagree += a != b
            colliding += not a
            total += 1
    assert total >= 2000
    assert disagree == 0
    assert 0.1 * total < colliding < 0.9 * total  # both outcomes well represented


@needs_mbm
def test_broad_phase_matches_all_pairs_check_including_repeated_queries(mbm_suite):
    """The broad phase finds what the all-pairs check finds, query after query.

    Pinocchio's DynamicAABBTreeArray broad phase misses about 20 % of these collisions
    (docs/architecture.md): the checker must not be built on it.
    """
    problem = mbm_suite.problem("bookshelf_tall_panda", 1)
    chk = make_checker(problem.robot, problem.world)
    gm, gd = chk.geometry_model, pin.GeometryData(chk.geometry_model)
    model, data = problem.robot.model, problem.robot.model.createData()
    rng = np.random.default_rng(3)
    for _ in range(400):
        q = problem.robot.space.random_configuration(rng)
        truth = not pin.computeCollisions(model, data, gm, gd, q, True)
        assert chk.is_valid(q) == truth
        assert chk.is_valid(q) == truth  # the same state twice


def test_colliding_pair_is_named_and_allowed_pairs_are_skipped(panda):
    q = panda.space.neutral()
    hand = Kinematics(panda).frame_pose(q, "panda_hand")[:3, 3]
    ball = Obstacle("ball", Sphere(0.05), pose_from_xyz_rpy(hand, [0, 0, 0]))
    chk = make_checker(panda, World((ball,)))
    assert not chk.is_valid(q)
    pairs = chk.colliding_pairs(q)
    assert ("panda_hand", "ball") in pairs
    allowed = frozenset(frozenset((link, "ball")) for link, _ in pairs)
    assert make_checker(panda, World((ball,), allowed)).is_valid(q)
    fcl_pairs = make_checker(panda, World((ball,)), "python-fcl").colliding_pairs(q)
    assert set(fcl_pairs) == set(pairs)


def test_self_pairs_match_pinocchio_srdf_filter(panda):
    """Our self-collision pairs equal Pinocchio's all pairs minus the SRDF's disabled ones."""
    gm = panda.collision_model.copy()
    gm.addAllCollisionPairs()
    pin.removeCollisionPairs(panda.model, gm, panda.srdf_path)
    theirs = {
        frozenset((panda.geometry_link(p.first), panda.geometry_link(p.second)))
        for p in gm.collisionPairs
        if panda.geometry_link(p.first) != panda.geometry_link(p.second)
    }
    ours = {frozenset(p.names) for p in body_pairs(panda, World()) if not p.b_is_obstacle}
    assert ours == theirs


def test_margin_query_is_a_clearance_certificate(panda, rng):
    """A state free with margin m is at least m from everything (checked by distance on hulls)."""
    world = _box_world()
    chk = make_checker(panda, world)
    gm = chk._hull_model
    gd = pin.GeometryData(gm)
    model, data = panda.model, panda.model.createData()
    obstacle = np.array([p.b_is_obstacle for p in chk.pairs])
    seen = refused = 0
    for _ in range(300):
        q = panda.space.random_configuration(rng)
        m = rng.uniform(0.0, 0.05)
        margins = np.where(obstacle, m, 0.1 * m)  # per-pair margins
        if chk.is_valid_with_margins(q, margins):
            pin.computeDistances(model, data, gm, gd, q)
            d = np.array([r.min_distance for r in gd.distanceResults])
            assert np.all(d >= margins - 1e-6)
            seen += 1
        elif chk.is_valid(q):
            refused += 1
    assert seen > 20 and refused > 5  # both answers occur among free states


def test_hull_first_check_agrees_with_meshes(panda, rng):
    world = _box_world()
    chk = make_checker(panda, world)
    gm, gd = chk.geometry_model, pin.GeometryData(chk.geometry_model)
    model, data = panda.model, panda.model.createData()
    for _ in range(300):
        q = panda.space.random_configuration(rng)
        assert chk.is_valid(q) == (not pin.computeCollisions(model, data, gm, gd, q, True))


def test_convex_hulls_are_conservative(panda, rng):
    world = _box_world()
    exact = make_checker(panda, world)
    hull = make_checker(panda, world, convex_hulls=True)
    for _ in range(300):
        q = panda.space.random_configuration(rng)
        if hull.is_valid(q):
            assert exact.is_valid(q)


def test_the_pair_check_of_every_pair_is_the_whole_check(panda, rng):
    """`pairs_valid` with all pairs listed answers as `is_valid`, on meshes and on hulls."""
    world = _box_world()
    for chk in (make_checker(panda, world), make_checker(panda, world, convex_hulls=True)):
        every = np.arange(len(chk.pairs))
        answers = []
        for _ in range(300):
            q = panda.space.random_configuration(rng)
            answers.append(chk.is_valid(q))
            assert chk.pairs_valid(q, every) == answers[-1]
        assert 0 < sum(answers) < len(answers)


def test_unknown_backend():
    with pytest.raises(BackendNotFound, match="coal"):
        make_checker(None, World(), "bullet")  # type: ignore[arg-type]


def test_mesh_obstacles_in_both_backends(panda):
    import os

    from planner.model.erd import erd_share_dir
    from planner.world.shapes import Mesh

    stl = os.path.join(
        erd_share_dir(),
        "example-robot-data",
        "robots",
        "xarm_description",
        "meshes",
        "xarm7",
        "visual",
        "link_base.stl",
    )
    q = panda.space.neutral()
    hand = Kinematics(panda).frame_pose(q, "panda_hand")[:3, 3]
    world = World((Obstacle("part", Mesh(stl), pose_from_xyz_rpy(hand, [0, 0, 0])),))
    for backend in ("coal", "python-fcl"):
        chk = make_checker(panda, world, backend)
        assert not chk.is_valid(q)
        assert any(b == "part" for _, b in chk.colliding_pairs(q))
    far = World((Obstacle("part", Mesh(stl), pose_from_xyz_rpy([2.0, 0, 0], [0, 0, 0])),))
    assert make_checker(panda, far).is_valid(q)
    assert make_checker(panda, far, "python-fcl").is_valid(q)
