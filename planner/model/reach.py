"""How far robot points and pairs of bodies can move per unit of joint motion.

Bounds computed once per robot from its model (link offsets along the chain, prismatic
travel, the bounding sphere of each collision geometry), configuration-independent:
they set the discretisation of motion checks (`point_speed_bounds`) and the pair motion
weights of clearance certificates (`pair_motion_weights`).
"""

from __future__ import annotations

import math
import weakref

import numpy as np

from planner.model.robot import Robot

# Per robot, computed once (a plan call would otherwise spend about 2 ms on them):
# robot -> read-only arrays; weak keys, so a robot that goes takes its entries along.
_SPEED_BOUNDS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_JOINT_RADII: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def point_speed_bounds(robot: Robot) -> np.ndarray:
    """R (dof,): r_i bounds the speed of any robot point per unit speed of joint i [m/rad].

    Computed once per robot from the model: link offsets along the chain, prismatic
    travel, and the bounding sphere of each collision geometry. Configuration-independent.
    """
    if robot not in _SPEED_BOUNDS:
        _SPEED_BOUNDS[robot] = _frozen(_point_speed_bounds(robot))
    return _SPEED_BOUNDS[robot]


def _prismatic_travel(robot: Robot) -> np.ndarray:
    """(njoints,) [m] how far each prismatic joint of the model travels from 0 (0 otherwise)."""
    model = robot.model
    travel = np.zeros(model.njoints)
    for j in robot.joints:
        if j.kind == "prismatic":
            travel[model.getJointId(j.name)] = max(abs(j.lower), abs(j.upper))
    return travel


def _geometry_reach(g) -> float:
    """[m] the farthest point of collision geometry g from the origin of its carrying joint."""
    geo = g.geometry.clone()  # never touch shared geometry: live broad phases cache it
    geo.computeLocalAABB()
    centre = g.placement.act(np.asarray(geo.aabb_center, dtype=float))
    return float(np.linalg.norm(centre) + geo.aabb_radius)


def _point_speed_bounds(robot: Robot) -> np.ndarray:
    model = robot.model
    gm = robot.collision_model
    nj = model.njoints
    travel = _prismatic_travel(robot)
    # reach[j]: farthest point of the geometry carried directly by joint j, from j's origin
    reach = np.zeros(nj)
    for g in gm.geometryObjects:
        reach[g.parentJoint] = max(reach[g.parentJoint], _geometry_reach(g))
    parents = list(model.parents)
    r = np.zeros(robot.dof)
    for i, jnt in enumerate(robot.joints):
        jid = model.getJointId(jnt.name)
        if jnt.kind == "prismatic":
            r[i] = 1.0
            continue
        best = reach[jid]
        for k in range(jid + 1, nj):
            # walk up from k to jid, summing offsets; skip joints not in jid's subtree
            dist, a, inside = 0.0, k, False
            while a > 0:
                dist += np.linalg.norm(model.jointPlacements[a].translation) + travel[a]
                a = parents[a]
                if a == jid:
                    inside = True
                    break
            if inside:
                best = max(best, dist + reach[k])
        r[i] = best
    return r


def expected_point_motion(robot: Robot) -> float:
    """Mean of `R @ |u|` over unit joint directions u [m/rad].

    How far a robot point may move per radian of joint-space motion, on average over
    directions (`point_speed_bounds` R).

    `E|u_i|` is the same for every joint, `sqrt(2 / pi) / sqrt(n)` asymptotically; the
    exact value for n joints is Gamma(n/2) / (sqrt(pi) Gamma((n+1)/2)).
    """
    n = robot.dof
    e = math.exp(math.lgamma(n / 2) - math.lgamma((n + 1) / 2)) / math.sqrt(math.pi)
    return float(point_speed_bounds(robot).sum() * e)


def geometry_joint_radii(robot: Robot) -> np.ndarray:
    """Rho (ngeoms, dof): rho[g, i] bounds the distance from joint i's origin to geometry g.

    Zero where joint i does not carry g; 1 for a prismatic joint that carries g (its
    points move exactly as far as the joint). Computed once per robot.
    """
    if robot not in _JOINT_RADII:
        _JOINT_RADII[robot] = _frozen(_geometry_joint_radii(robot))
    return _JOINT_RADII[robot]


def _geometry_joint_radii(robot: Robot) -> np.ndarray:
    model = robot.model
    gm = robot.collision_model
    parents = list(model.parents)
    travel = _prismatic_travel(robot)
    col = {model.getJointId(j.name): i for i, j in enumerate(robot.joints)}
    kinds = [j.kind for j in robot.joints]
    rho = np.zeros((len(gm.geometryObjects), robot.dof))
    for gi, g in enumerate(gm.geometryObjects):
        dist = _geometry_reach(g)  # from the carrying joint
        a = g.parentJoint
        while a > 0:
            if a in col:
                i = col[a]
                rho[gi, i] = 1.0 if kinds[i] == "prismatic" else dist
            dist += float(np.linalg.norm(model.jointPlacements[a].translation)) + travel[a]
            a = parents[a]
    return rho


def pair_motion_weights(robot: Robot, pairs) -> np.ndarray:
    """W (npairs, dof): the distance of pair k changes by at most W[k] @ |dq| for a motion dq.

    A robot-obstacle pair moves with every joint that carries the robot body. For two
    robot bodies, joints that carry both move them rigidly together and drop out.
    """
    rho = geometry_joint_radii(robot)
    if not len(pairs):
        return np.zeros((0, robot.dof))
    a = np.array([p.a for p in pairs])
    b = np.array([p.b for p in pairs])
    obstacle = np.array([p.b_is_obstacle for p in pairs])
    ra = rho[a]
    rb = np.where(obstacle[:, None], 0.0, rho[np.where(obstacle, 0, b)])
    ca, cb = ra > 0, rb > 0
    # an obstacle carries nothing (rb = 0): the robot body's joints all count
    return np.where(ca & ~cb, ra, 0.0) + np.where(cb & ~ca, rb, 0.0)


__all__ = [
    "expected_point_motion",
    "geometry_joint_radii",
    "pair_motion_weights",
    "point_speed_bounds",
]
