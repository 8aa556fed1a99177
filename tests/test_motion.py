"""Motion validation: displacement bounds, bisection order, certified segments."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from planner.collision import CertificateRule, make_checker
from planner.kinematics.kinematics import Kinematics
from planner.model.reach import pair_motion_weights, point_speed_bounds
from planner.model.spatial import pose_from_xyz_rpy
from planner.planning.motion import (
    CertifiedSegmentValidator,
    SegmentValidator,
    bisection_order,
    interpolate_path,
)
from planner.world.shapes import Box
from planner.world.world import Obstacle, World


def test_bisection_order_is_a_permutation_starting_in_the_middle():
    for n in (2, 3, 7, 16, 101):
        order = bisection_order(n)
        ks = np.rint(order * n).astype(int)
        assert sorted(ks.tolist()) == list(range(1, n))
        assert ks[0] == n // 2
    assert bisection_order(1).size == 0


def _vertices_world(robot, q):
    """World coordinates of every collision-mesh vertex at q."""
    data = robot.model.createData()
    gd = pin.GeometryData(robot.collision_model)
    pin.forwardKinematics(robot.model, data, robot.space.q_pin(q))
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, gd)
    pts = []
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    for g, M in zip(robot.collision_model.geometryObjects, gd.oMg, strict=True):
        geo = g.geometry
        if hasattr(geo, "vertices"):
            v = np.asarray(geo.vertices())
        elif hasattr(geo, "halfSide"):
            v = corners * np.asarray(geo.halfSide)
        else:
            continue
        pts.append(v @ M.rotation.T + M.translation)
    return np.vstack(pts)


def test_point_speed_bound_holds_for_every_mesh_vertex(panda, rng):
    r = point_speed_bounds(panda)
    worst = 0.0
    for _ in range(50):
        q = panda.space.random_configuration(rng)
        dq = rng.normal(size=panda.dof) * rng.uniform(0.01, 0.5)
        moved = np.linalg.norm(_vertices_world(panda, q + dq) - _vertices_world(panda, q), axis=1)
        bound = r @ np.abs(dq)
        assert moved.max() <= bound + 1e-9
        worst = max(worst, moved.max() / bound)
    assert worst > 0.3  # the bound is not absurdly loose


def test_pair_weights_bound_the_change_of_every_pair_distance(panda, rng):
    world = World(
        (Obstacle("block", Box((0.2, 0.3, 0.4)), pose_from_xyz_rpy([0.5, 0.1, 0.2], [0, 0, 0.3])),)
    )
    chk = make_checker(panda, world)
    W = pair_motion_weights(panda, chk.pairs)
    gm = chk._hull_model  # convex: coal's distances are exact
    gd = pin.GeometryData(gm)
    data = panda.model.createData()

    def distances(q):
        pin.computeDistances(panda.model, data, gm, gd, q)
        return np.array([r.min_distance for r in gd.distanceResults])

    for _ in range(40):
        q = panda.space.random_configuration(rng)
        dq = rng.normal(size=panda.dof) * 0.05
        d0, d1 = distances(q), distances(q + dq)
        sep = (d0 > 0) & (d1 > 0)  # penetration depths are not distances
        assert np.all(np.abs(d1 - d0)[sep] <= (W @ np.abs(dq))[sep] + 1e-7)


@pytest.fixture(scope="module")
def thin_board_case():
    """The hand sweeps past a 5 mm board that a coarse discrete check steps over."""
    from planner.model.robot import Robot

    robot = Robot.from_name("panda")
    qa = np.array([-0.4, 0.3, 0.0, -1.8, 0.0, 2.1, 0.785])
    qb = qa.copy()
    qb[0] = 0.4
    # a radial board at the height of the fingertips, at the first sweep angle that the
    # coarse check steps over
    for angle in np.linspace(-0.3, 0.3, 61):
        qm = qa.copy()
        qm[0] = angle
        tip = Kinematics(robot).frame_pose(qm, "panda_hand_tcp")[:3, 3]
        board = Obstacle("board", Box((0.3, 0.005, 0.02)), pose_from_xyz_rpy(tip, [0, 0, angle]))
        world = World((board,))
        chk = make_checker(robot, world)
        if (
            chk.is_valid(qa)
            and chk.is_valid(qb)
            and SegmentValidator(robot, chk.is_valid, 0.15).check(qa, qb)
        ):
            return robot, world, qa, qb
    raise AssertionError("no board position found")


def test_certified_check_catches_what_a_coarse_check_misses(thin_board_case):
    robot, world, qa, qb = thin_board_case
    chk = make_checker(robot, world)
    assert chk.is_valid(qa) and chk.is_valid(qb)
    dense = interpolate_path(robot, np.array([qa, qb]), 0.001)
    assert not all(chk.is_valid(q) for q in dense)  # the motion does hit the board
    coarse = SegmentValidator(robot, chk.is_valid, 0.15)
    assert coarse.check(qa, qb)  # ... and 15 cm steps miss it
    assert not CertifiedSegmentValidator(robot, chk, CertificateRule(1e-4)).check(qa, qb)


def test_certified_check_accepts_a_free_motion_with_few_queries(thin_board_case):
    robot, world, qa, qb = thin_board_case
    far = World(
        (Obstacle("board", world.obstacles[0].shape, pose_from_xyz_rpy([2, 0, 0], [0, 0, 0])),)
    )
    chk = make_checker(robot, far)
    cert = CertifiedSegmentValidator(robot, chk, CertificateRule(1e-4))
    assert cert.check(qa, qb)
    certified_queries = chk.checks
    discrete = SegmentValidator(robot, chk.is_valid, 0.002)
    assert discrete.check(qa, qb)
    assert certified_queries * 5 < chk.checks - certified_queries
