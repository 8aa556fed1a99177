"""Collision checking with coal (FCL's maintained successor) through Pinocchio's broad phase.

The default backend: one call into C++ per configuration (FK, geometry placements,
broad phase, narrow phase), about 15 us for the Panda among ten boxes.
"""

from __future__ import annotations

from functools import cached_property
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from planner.collision.base import BodyPair, CollisionChecker, PairClearance
from planner.collision.shapes import geometry_model
from planner.model.robot import Robot
from planner.world.world import World

# [m] a hull pair this close counts as touching in `pairs_valid`, so a hull answer never
# clears a pair on GJK's last micrometres (measured with the cached guess Pinocchio
# enables: 2 of 5090 near-contact Fetch states, hull said apart at -3.7 um without it)
HULL_TOLERANCE = 1e-4

# [m] the security margin of every collision request: GJK stops within its tolerance
# (coal's default 1e-6 m) of the distance, so a penetration shallower than that can read
# free (measured: sliding Baxter finger-tip cylinder on a shelf board, 5 of 27 contacts
# missed at 1e-6 m deep, 1 at 1e-5 m; none with this margin). A pair closer than it
# collides: the verdict errs towards collision, by at most GJK's own error.
GJK_SECURITY = 1e-6


def fresh_guess(data: pin.GeometryData) -> pin.GeometryData:
    """`data` with every query starting from coal's default GJK guess: verdicts of the state alone.

    Pinocchio enables coal's cached GJK guess: each query starts from the separating
    direction of the query before it, so a state's verdict depends on the state asked
    before it (measured: Baxter finger-tip cylinder on a shelf board, 27 contacts 0.1 um
    deep, 17 read colliding from a fresh start and 13 after a free neighbour).
    The requests are replaced by copies of coal's defaults (Pinocchio's, less the cached
    guess; contacts off as Pinocchio has them) in one assignment per vector: setting the
    deprecated flag request by request costs about 4 us each, a millisecond per checker.
    """
    collision = coal.CollisionRequest()
    collision.enable_contact = False
    requests = coal.StdVec_CollisionRequest()
    requests.extend([collision] * len(data.collisionRequests))
    data.collisionRequests = requests
    distances = coal.StdVec_DistanceRequest()
    distances.extend([coal.DistanceRequest()] * len(data.distanceRequests))
    data.distanceRequests = distances
    return data


class CoalChecker(CollisionChecker, PairClearance):
    """coal broad-phase collision checking (the default backend's exact level).

    `convex_hulls=True` replaces each link mesh by its convex hull: a superset of the
    mesh, so a configuration it calls free is free for the mesh too. Padding the geometry
    does not hold (`Robot.geometry_margins`, per pair in `padding` [m]) is a security
    margin of every query.
    """

    backend = "coal"

    def __init__(
        self,
        robot: Robot,
        world: World,
        *,
        convex_hulls: bool = False,
        pairs: list[BodyPair] | None = None,
    ):
        super().__init__(robot, world, pairs)
        self.convex_hulls = convex_hulls
        gm = geometry_model(robot, world, self.pairs, convex_hulls=convex_hulls)
        self.geometry_model = gm
        self._n_robot = robot.collision_model.ngeoms
        self.geometry_data = fresh_guess(pin.GeometryData(gm))
        self._model = robot.model
        self._data = robot.model.createData()
        ng = gm.ngeoms
        ia = np.array([p.a for p in self.pairs], dtype=np.int64)
        ib = np.array([p.b + self._n_robot if p.b_is_obstacle else p.b for p in self.pairs])
        self._margin_flat = ia * ng + ib  # upper triangle: ia < ib for every pair
        self._margins = np.zeros((ng, ng))
        # the pairs' padding (`CollisionChecker.padding`) and `GJK_SECURITY`: the security
        # margin of every query
        self._padded = bool(self.padding.any())
        self._set_margins(gm, self.geometry_data, self.padding)
        # The dynamic AABB tree: its array variant and SaP miss collisions here (measured:
        # 80 % and 99.97 % agreement with the all-pairs check on 3000 random Panda states).
        self._manager = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(
            self._model, gm, self.geometry_data
        )
        self._q_pin = robot.space.q_pin
        self._pair_names = [p.names for p in self.pairs]
        # Convex hulls contain their meshes: a state free for the hulls is free for the
        # meshes, and hull queries are cheaper (GJK instead of BVH traversal). So a plain
        # check asks the hulls first and the meshes only when the hulls touch, and margin
        # queries (clearance certificates) run on the hulls alone.
        self._hull_model = (
            gm if convex_hulls else geometry_model(robot, world, self.pairs, convex_hulls=True)
        )
        self._hull_data = fresh_guess(pin.GeometryData(self._hull_model))
        self._set_margins(self._hull_model, self._hull_data, self.padding)
        self._hull_manager = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(
            self._model, self._hull_model, self._hull_data
        )

    @cached_property
    def _margin_query(self) -> tuple[pin.GeometryData, Any]:
        """(data, broad phase) of margin queries on the hulls: built on first use."""
        data = fresh_guess(pin.GeometryData(self._hull_model))
        manager = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(
            self._model, self._hull_model, data
        )
        return data, manager

    @cached_property
    def _exact_margin_query(self) -> tuple[pin.GeometryData, Any]:
        """The same on the exact geometry, for where a hull is too coarse.

        A hand's hull spans the gap between its fingers, where grasped objects sit.
        """
        data = fresh_guess(pin.GeometryData(self.geometry_model))
        manager = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(
            self._model, self.geometry_model, data
        )
        return data, manager

    @cached_property
    def _pair_hull_data(self) -> pin.GeometryData:
        """Hull data whose pairs count as touching within `HULL_TOLERANCE` (`pairs_valid`).

        Its queries keep Pinocchio's cached GJK guess (a query starts from the last
        separating direction of its pair: 1.5-2x faster along a motion): the tolerance
        is 27 times the largest error measured with the cached guess (3.7 um), and a pair
        it calls touching goes on to the exact geometry, whose queries start fresh.
        """
        data = pin.GeometryData(self._hull_model)
        self._set_margins(self._hull_model, data, self.padding + HULL_TOLERANCE)
        return data

    def _set_margins(self, model: pin.GeometryModel, data: pin.GeometryData, m: np.ndarray) -> None:
        """Security margins `m` (P,) [m] of the pairs on `data`, each plus `GJK_SECURITY`."""
        self._margins.flat[self._margin_flat] = m + GJK_SECURITY
        data.setSecurityMargins(model, self._margins, True, False)

    def is_valid(self, q: np.ndarray) -> bool:
        """True if `q` is collision-free (hulls first, the exact geometry where they touch)."""
        self.checks += 1
        qp = self._q_pin(q)
        model, data = self._model, self._data
        if not pin.computeCollisions(model, data, self._hull_manager, qp, True):
            return True
        if self.convex_hulls:
            return False
        return not pin.computeCollisions(model, data, self._manager, qp, True)

    def is_valid_with_margins(
        self, q: np.ndarray, margins: np.ndarray, *, exact: bool = False
    ) -> bool:
        """True if every pair k is at least `margins[k]` [m] apart at `q` (one broad-phase query).

        With margins this is a clearance certificate: the distance of pair k exceeds
        `margins[k]` wherever the answer is True. The query runs on the convex hulls
        (cheap, conservative), or on the exact geometry with `exact=True`, where a
        negative margin is raised to 0 (coal's mesh queries take none), so that pair is
        checked for collision only.
        """
        self.checks += 1
        if exact:
            (data, manager), model = self._exact_margin_query, self.geometry_model
            margins = np.maximum(margins, 0.0)
        else:
            (data, manager), model = self._margin_query, self._hull_model
        self._set_margins(model, data, margins + self.padding if self._padded else margins)
        return not pin.computeCollisions(self._model, self._data, manager, self._q_pin(q), True)

    def pairs_valid(self, q: np.ndarray, pairs: np.ndarray) -> bool:
        """True if none of the pairs `pairs` collides at `q`; the other pairs are not looked at.

        For a caller that has proven the others apart (the sphere hierarchy): pair by
        pair in the order given, the hulls (`HULL_TOLERANCE` apart proves a pair apart),
        then the exact geometry where they touch; the first collision ends the check, so
        a caller lists the likeliest first. About half the cost of `is_valid` when a
        tenth of the pairs are listed (`scripts/bench_checker.py`).
        """
        self.checks += 1
        if not len(pairs):
            return True
        qp = self._q_pin(q)
        gm, gd = self.geometry_model, self.geometry_data
        if self.convex_hulls:  # the hulls are the geometry
            pin.updateGeometryPlacements(self._model, self._data, gm, gd, qp)
            return not any(pin.computeCollision(gm, gd, k) for k in pairs.tolist())
        hm, hd = self._hull_model, self._pair_hull_data
        pin.updateGeometryPlacements(self._model, self._data, hm, hd, qp)
        placed = False
        for k in pairs.tolist():
            if pin.computeCollision(hm, hd, k):
                if not placed:
                    pin.updateGeometryPlacements(self._model, self._data, gm, gd, qp)
                    placed = True
                if pin.computeCollision(gm, gd, k):
                    return False
        return True

    def pairs_distance_bounds(
        self, q: np.ndarray, pairs: np.ndarray, *, exact: bool = False
    ) -> np.ndarray:
        """Lower bounds [m] on the distances of the pairs `pairs` at `q` (<= 0: touching).

        One placement update, then one distance query per listed pair, on the hulls
        (solids that contain the meshes: their distance bounds the meshes') or, with
        `exact=True`, the exact geometry, less `HULL_TOLERANCE` for GJK's and the pair's
        padding. A distance says more than a margin query for about its cost: a
        certificate that falls short still gains the clearance the pair has.
        """
        self.checks += 1
        if exact or self.convex_hulls:
            model, data = self.geometry_model, self.geometry_data
        else:
            model, data = self._hull_model, self._pair_hull_data
        pin.updateGeometryPlacements(self._model, self._data, model, data, self._q_pin(q))
        distance = pin.computeDistance
        ks = pairs.tolist()
        out = np.fromiter(
            (distance(model, data, k).min_distance - HULL_TOLERANCE for k in ks), float, len(ks)
        )
        if self._padded:
            out -= self.padding[pairs]
        return out

    @cached_property
    def _pair_margin_data(self) -> tuple[pin.GeometryData, pin.GeometryData]:
        """(hull data, exact data) whose requests' margins `pairs_margin_bounds` sets per pair."""
        return pin.GeometryData(self._hull_model), pin.GeometryData(self.geometry_model)

    def pairs_margin_bounds(
        self, q: np.ndarray, pairs: np.ndarray, wanted: np.ndarray, *, exact: bool = False
    ) -> np.ndarray:
        """Lower bounds [m]: `wanted[i]` where pair `pairs[i]` is that far apart, else -inf.

        A yes/no query per pair with the wanted clearance (plus `HULL_TOLERANCE` and the
        pair's padding) as its security margin, on the hulls or, with `exact=True`, the
        exact geometry. Where a distance query is slow (an octree: milliseconds, as it
        looks for the nearest voxel) the margin query stops at the first voxel within it.
        """
        self.checks += 1
        hull, full = self._pair_margin_data
        if exact or self.convex_hulls:
            model, data = self.geometry_model, full
        else:
            model, data = self._hull_model, hull
        pin.updateGeometryPlacements(self._model, self._data, model, data, self._q_pin(q))
        out = np.full(len(pairs), -np.inf)
        margins = np.asarray(wanted, dtype=float) + HULL_TOLERANCE
        if self._padded:
            margins = margins + self.padding[pairs]
        for i, k in enumerate(pairs.tolist()):
            data.collisionRequests[k].security_margin = float(margins[i])
            if not pin.computeCollision(model, data, k):
                out[i] = wanted[i]
        return out

    def clearances(
        self,
        q: np.ndarray,
        need: np.ndarray,
        c: np.ndarray,
        *,
        finish: bool,
        decide: bool,
        exact_margin: float,
    ) -> bool:
        """Margin queries as clearances (`PairClearance.clearances`).

        One broad-phase margin query on the hulls: if every pair has its need, c is the
        need. Else the state is checked, and with `finish` the need is asked of the
        exact geometry (if it is at most `exact_margin`); a need it cannot prove leaves
        c at 0. Without sphere bounds a pair's distance costs a narrow phase of its
        own, so yes/no queries of all pairs at once answer here.
        """
        asked = need >= 0.0
        margins = np.where(asked, need, 0.0)  # the skipped pairs are proven apart already
        if self.is_valid_with_margins(q, margins):
            c[asked] = margins[asked]
            return True
        if decide and not self.is_valid(q):
            return False
        if finish and margins.max() <= exact_margin:
            if self.is_valid_with_margins(q, margins, exact=True):
                c[asked] = margins[asked]
                return True
        c[asked] = 0.0
        return True

    def colliding_pairs(self, q: np.ndarray) -> list[tuple[str, str]]:
        """Names of every colliding pair at `q`."""
        pin.computeCollisions(
            self._model, self._data, self.geometry_model, self.geometry_data, self._q_pin(q), False
        )
        return [
            self._pair_names[k]
            for k, r in enumerate(self.geometry_data.collisionResults)
            if r.isCollision()
        ]

    def clearance(self, q: np.ndarray) -> float:
        """The smallest distance [m] over all checked pairs at `q` (< 0 when in collision).

        Distances of padded geometry are to the padded geometry.
        """
        pin.computeDistances(
            self._model, self._data, self.geometry_model, self.geometry_data, self._q_pin(q)
        )
        d = [r.min_distance for r in self.geometry_data.distanceResults]
        return float(np.min(np.asarray(d) - self.padding)) if d else np.inf
