"""Self pairs that can never collide, proven over the one joint that moves them apart.

Two robot bodies whose relative pose depends on a single planning joint j (every other
joint carries both, or neither: row k of `pair_motion_weights` has one nonzero entry w)
are a function of q_j alone, and their distance d changes by at most w |dq_j|
(`planner.model.reach`). Walking q_j over its whole range from the lower limit, each
exact distance d > 0 proves the pair apart on [q_j - d / w, q_j + d / w], so the next
state is q_j + d / w: a pair whose walk reaches the upper limit can never collide, and
checking it is work that proves nothing (a UR5's wrist 2 and flange stay 19.7 mm apart
at every wrist-3 angle, where their sphere covers overlap: every state of every motion
went to the exact check). A state at which the pair touches, or a walk longer than
`MAX_STEPS`, keeps the pair. This is the adjacency matrix MoveIt's setup assistant
builds by sampling ("never in collision"), with a proof instead of samples, for the
pairs it can prove.
"""

from __future__ import annotations

import weakref

import numpy as np
import pinocchio as pin

from planner.collision.shapes import geometry_model
from planner.model.reach import pair_motion_weights
from planner.model.robot import Robot
from planner.world.world import World

MAX_STEPS = 400  # exact distances per pair at most
TOLERANCE = 1e-4  # [m] taken off every distance (GJK's and the meshes' rounding)

# per robot, dropped with it (a grasp derives a robot per attached object)
_PROVEN: weakref.WeakKeyDictionary[Robot, frozenset[tuple[int, int]]] = weakref.WeakKeyDictionary()


def never_in_contact(robot: Robot, pairs: list) -> frozenset[tuple[int, int]]:
    """The self pairs (a, b) of `pairs` (`BodyPair`s) proven never to collide; once per robot."""
    if robot not in _PROVEN:
        _PROVEN[robot] = _prove(robot, [p for p in pairs if not p.b_is_obstacle])
    return _PROVEN[robot]


def _prove(robot: Robot, pairs: list) -> frozenset[tuple[int, int]]:
    W = pair_motion_weights(robot, pairs)
    rows = [k for k in range(len(pairs)) if np.count_nonzero(W[k]) == 1]
    if not rows:
        return frozenset()
    one, W1 = [pairs[k] for k in rows], W[rows]
    empty = World(())
    # hulls hold the meshes: a hull distance bounds the meshes' for a tenth of its cost;
    # the meshes are asked only where the hulls touch
    hulls, meshes = (geometry_model(robot, empty, one, convex_hulls=c) for c in (True, False))
    hull_data, mesh_data = pin.GeometryData(hulls), pin.GeometryData(meshes)
    data = robot.model.createData()
    space = robot.space
    margins = robot.geometry_margins
    proven = set()
    for k, p in enumerate(one):
        j = int(np.flatnonzero(W1[k])[0])
        lo, hi = space.sampling_lower[j], space.sampling_upper[j]
        w = float(W1[k, j])
        pad = margins[p.a] + margins[p.b] + TOLERANCE
        q = space.neutral()
        t = lo
        for _ in range(MAX_STEPS):
            q[j] = t
            qp = space.q_pin(q)
            pin.updateGeometryPlacements(robot.model, data, hulls, hull_data, qp)
            d = pin.computeDistance(hulls, hull_data, k).min_distance - pad
            if d <= 0.0:
                pin.updateGeometryPlacements(robot.model, data, meshes, mesh_data, qp)
                d = pin.computeDistance(meshes, mesh_data, k).min_distance - pad
            if d <= 0.0:
                break
            if t >= hi:
                proven.add((p.a, p.b))
                break
            t = min(t + d / w, hi)
    return frozenset(proven)


__all__ = ["MAX_STEPS", "TOLERANCE", "never_in_contact"]
