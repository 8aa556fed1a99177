"""The independent re-check catches what it must: collisions between waypoints, limits, shapes."""

from __future__ import annotations

import numpy as np

from planner.kinematics.kinematics import Kinematics
from planner.model.spatial import pose_from_xyz_rpy
from planner.planning.verify import recheck_path
from planner.world.shapes import Box
from planner.world.world import Obstacle, World


def test_recheck_finds_a_collision_between_two_free_waypoints(panda):
    qa = np.array([-0.6, 0.3, 0.0, -1.8, 0.0, 2.1, 0.785])
    qb = qa.copy()
    qb[0] = 0.6
    mid = qa.copy()
    mid[0] = 0.0
    hand = Kinematics(panda).frame_pose(mid, "panda_hand")[:3, 3]
    wall = World((Obstacle("wall", Box((0.3, 0.01, 0.3)), pose_from_xyz_rpy(hand, [0, 0, 0])),))
    for backend in ("python-fcl", "coal"):
        check = recheck_path(panda, wall, np.array([qa, qb]), step=0.005, backend=backend)
        assert not check.valid
        assert any(b == "wall" for _, b in check.pairs)
        assert 1 < check.states_checked < 250
    assert recheck_path(panda, World(), np.array([qa, qb])).valid


def test_recheck_reports_limits_and_bad_shapes(panda):
    q = panda.space.neutral()
    out = q.copy()
    out[3] = 0.5  # panda_joint4 must be negative
    check = recheck_path(panda, World(), np.array([q, out]))
    assert not check.valid and "panda_joint4" in check.limit_violation
    assert not recheck_path(panda, World(), np.zeros((3, 6))).valid
