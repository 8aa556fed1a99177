"""The collision hierarchy: sphere covers in front of the exact coal check.

A state is decided at the cheapest level that can prove the answer:

1. **outer spheres** (`planner.collision.spheres`) contain each link's geometry: if no
   checked pair's spheres overlap, the state is free on the meshes;
2. **inner spheres** lie inside the geometry: if one overlaps an obstacle that the link
   cannot enclose, the state collides on the meshes;
3. only the states these cannot decide go to the exact check (`CoalChecker`: convex
   hulls, then meshes).

The same spheres give a **distance lower bound** for every pair at once (the smallest
distance between their spheres), which certifies motion: a pair whose bound exceeds how
far its bodies can move towards each other stays apart (`CertifiedSegmentValidator`).
All of it runs in compiled kernels (`planner.collision.kernels`), one call per state or
per batch of states.

When is an inner sphere a proof? The exact check treats a mesh as its surface and a
primitive as a solid. An inner sphere inside a solid primitive that overlaps a solid
obstacle proves contact. Inside a mesh it proves contact if the obstacle also reaches
outside the mesh: guaranteed when the obstacle is wider (its diameter) than the link's
bounding sphere. Mesh obstacles are bounded by their oriented box (outer level only).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import coal
import numpy as np

from planner.collision import callback
from planner.collision import kernels as K
from planner.collision.base import (
    CollisionChecker,
    CompiledDecisions,
    PairClearance,
    body_pairs,
)
from planner.collision.certificate import CertificateRule, MotionVerdict
from planner.collision.coal_backend import CoalChecker
from planner.collision.shapes import coal_shape
from planner.collision.spheres import SphereSet, SphereSettings, robot_spheres
from planner.model.robot import Robot, joint_axis
from planner.world.shapes import Box, Cylinder, Mesh, Octree, ShapeTable, Sphere
from planner.world.world import Obstacle, World

_SOLID = (coal.Box, coal.Sphere, coal.Cylinder, coal.Capsule, coal.ConvexBase)


@dataclass(frozen=True)
class HierarchySettings:
    """Knobs of the sphere level."""

    spheres: SphereSettings = field(default_factory=SphereSettings)
    # [m] certificates refine a pair to its spheres only below this clearance: farther
    # pairs keep their coarse bound (it certifies most of a motion already)
    refine_cap: float = 0.05


def _joint_kind(jm) -> int:
    short = jm.shortname()
    if short.startswith("JointModelP"):
        return K.PRISMATIC
    return K.REVOLUTE  # revolute, revolute unbounded (continuous), unaligned revolute


def joint_table(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """The kinematic tree as kernel arrays: `jf` (J, JF_COLUMNS) float and `ji` (J, 3) int."""
    model = robot.model
    J = model.njoints
    jf = np.zeros((J, K.JF_COLUMNS))
    ji = np.zeros((J, 3), dtype=np.int64)
    index = {model.getJointId(j.name): i for i, j in enumerate(robot.joints)}
    for j in range(1, J):
        M = model.jointPlacements[j]
        jm = model.joints[j]
        jf[j, K.JF_ROTATION : K.JF_ROTATION + 9] = M.rotation.reshape(-1)
        jf[j, K.JF_TRANSLATION : K.JF_TRANSLATION + 3] = M.translation
        jf[j, K.JF_AXIS : K.JF_AXIS + 3] = joint_axis(jm)
        ji[j, K.JI_PARENT], ji[j, K.JI_KIND] = model.parents[j], _joint_kind(jm)
        ji[j, K.JI_INDEX] = index[j]
    return jf, ji


def _groups(centres: np.ndarray, radii: np.ndarray, size: int = 6) -> list[np.ndarray]:
    """Indices of the spheres split into compact groups of about `size` (a few k-means steps)."""
    n = len(radii)
    k = max(1, int(np.ceil(n / size)))
    if k == 1:
        return [np.arange(n)]
    seeds = centres[np.linspace(0, n - 1, k).astype(int)].copy()
    for _ in range(8):
        label = np.argmin(np.linalg.norm(centres[:, None] - seeds[None], axis=2), axis=1)
        for j in range(k):
            if (label == j).any():
                seeds[j] = centres[label == j].mean(axis=0)
    return [np.flatnonzero(label == j) for j in range(k) if (label == j).any()]


def _enclosing(centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, float]:
    """A sphere containing the spheres (centre of their box, farthest reach)."""
    c = 0.5 * (centres.min(axis=0) + centres.max(axis=0))
    return c, float(np.max(np.linalg.norm(centres - c, axis=1) + radii)) * (1 + 1e-12)


# the argument types whose kernels a checker of this process already ran (`_warm_up`)
_WARM_TYPES: set[tuple] = set()


def _kind(a) -> tuple:
    """What a compiled function specialises an argument on: an array's dtype, rank, layout."""
    if isinstance(a, np.ndarray):
        return (a.dtype.str, a.ndim, a.flags.c_contiguous)
    return (type(a),)


# RobotSpheres per robot object (weak: they go when the robot goes)
_BUILT: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


@dataclass(frozen=True)
class RobotSpheres:
    """Every collision geometry's spheres, in its parent joint's frame, as kernel arrays."""

    sets: tuple[SphereSet, ...]  # per geometry, in the geometry's own frame, unpadded
    solid: np.ndarray  # (G,) bool: the exact check treats the geometry as a solid
    jf: np.ndarray
    ji: np.ndarray
    so: np.ndarray  # (S, 5) outer: centre (joint frame), radius, joint; sorted by group
    go: np.ndarray  # (Gr, 5) groups: centre, radius, joint
    gsph: np.ndarray  # (Gr + 1,) sphere starts per group
    gg: np.ndarray  # (G + 1,) group starts per geometry
    gb: np.ndarray  # (G, 5) bounding spheres
    si: np.ndarray  # (I, 5) inner
    gi: np.ndarray  # (G + 1,)

    @classmethod
    def of(cls, robot: Robot, settings: SphereSettings | None = None) -> RobotSpheres:
        """Covers of `robot`'s collision model (computed once, then read from the disk cache).

        Built once per robot object and settings (held as long as the robot lives): every
        checker of that robot shares them, since the kernels only read them.
        """
        settings = settings or SphereSettings()
        held = _BUILT.setdefault(robot, {})
        if settings not in held:
            held[settings] = cls._build(robot, settings)
        return held[settings]

    @classmethod
    def _build(cls, robot: Robot, settings: SphereSettings) -> RobotSpheres:
        geoms = robot.collision_model.geometryObjects
        sets, outer, groups, inner, bound = [], [], [], [], []
        gsph, gg, gi = [0], [0], [0]
        # padding the geometry does not hold (meshes): every sphere of it grows by as much,
        # outer ones to contain the padded geometry, inner ones as it reaches that far too
        margins = robot.geometry_margins
        covers = robot_spheres([(g.name, g.geometry) for g in geoms], settings, robot=robot.name)
        for g, margin, s in zip(geoms, margins, covers, strict=True):
            sets.append(s)
            placed = s.transformed(g.placement.homogeneous)  # into the parent joint's frame
            j = float(g.parentJoint)
            C, R = placed.outer_centres, placed.outer_radii + margin
            for idx in _groups(C, R):
                c, r = _enclosing(C[idx], R[idx])
                groups.append([*c, r, j])
                outer.append(np.column_stack([C[idx], R[idx], np.full(len(idx), j)]))
                gsph.append(gsph[-1] + len(idx))
            gg.append(len(groups))
            IC, IR = placed.inner_centres, placed.inner_radii + margin
            inner.append(np.column_stack([IC, IR, np.full(len(IR), j)]).reshape(-1, 5))
            gi.append(gi[-1] + len(IR))
            c, r = _enclosing(C, R)
            bound.append([*c, r, j])
        jf, ji = joint_table(robot)
        return cls(
            tuple(sets),
            np.array([isinstance(g.geometry, _SOLID) for g in geoms], dtype=bool),
            jf,
            ji,
            np.vstack(outer) if outer else np.zeros((0, 5)),
            np.array(groups, dtype=float).reshape(-1, 5),
            np.array(gsph, dtype=np.int64),
            np.array(gg, dtype=np.int64),
            np.array(bound, dtype=float).reshape(-1, 5),
            np.vstack(inner) if inner else np.zeros((0, 5)),
            np.array(gi, dtype=np.int64),
        )

    @property
    def packed(self) -> tuple[np.ndarray, np.ndarray]:
        """(sp, ix): every sphere and every index in the kernels' layout (`kernels`)."""
        sp = np.ascontiguousarray(np.vstack([self.so, self.go, self.gb, self.si]))
        sizes = [len(self.so), len(self.go), len(self.gb), len(self.si)]
        ix = np.concatenate([sizes, self.gsph, self.gg, self.gi]).astype(np.int64)
        return sp, ix

    def bound_radius(self, g: int) -> float:
        """Radius of geometry g's bounding sphere [m]."""
        return float(self.gb[g, 3])


def _mesh_box(o: Obstacle) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """A mesh obstacle as the oriented box of its vertices (it contains the mesh)."""
    geom = coal_shape(o.shape, f"obstacle '{o.name}'")
    V = np.asarray(geom.vertices(), dtype=float)
    lo, hi = V.min(axis=0), V.max(axis=0)
    centre = o.pose[:3, :3] @ (0.5 * (lo + hi)) + o.pose[:3, 3]
    return K.BOX, o.pose[:3, :3], centre, 0.5 * (hi - lo)


MAX_GRID_CELLS = 16_000_000  # a distance grid beyond this (128 MB) is not built
_GRIDS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # Octree -> its grid


@dataclass(frozen=True)
class DistanceGrid:
    """Lower bounds [m] on the distance from each cell's centre to the occupied voxels' cubes.

    The cells are the octree's voxels, over its box grown by one cell, in the obstacle's
    frame: `corner` (3,) is the lower corner of cell (0, 0, 0), `dims` (3,) the cells per
    axis, `distances` the values flattened x-major (0 in an occupied cell).
    """

    corner: np.ndarray
    cell: float
    dims: np.ndarray
    distances: np.ndarray


CUBE_WINDOW = 6  # [cells] reach of the exact transform of distances to voxel cubes


def _cube_distance_transform(free: np.ndarray, window: int = CUBE_WINDOW) -> np.ndarray:
    """Lower bounds [cells] on the distance from each cell's centre to the occupied cubes.

    The distance from the centre of cell i to the cube of cell j is the norm of
    max(|i - j| - 1/2, 0) per axis: a sum of per-axis terms, so its minimum over the
    occupied cells separates into one pass per axis, as the Euclidean distance
    transform does (Felzenszwalb and Huttenlocher, "Distance transforms of sampled
    functions", 2012). Each pass looks `window` cells either way; a cell farther than
    that adds at least (window + 1/2)^2, so every value is capped there (exact below
    the cap, a lower bound at it).
    """
    g = np.where(free, np.inf, 0.0)
    cap = (window + 0.5) ** 2
    for axis in range(3):
        out = g.copy()
        n = g.shape[axis]
        for k in range(1, min(window, n - 1) + 1):
            f = (k - 0.5) ** 2
            lo = [slice(None)] * 3
            hi = [slice(None)] * 3
            lo[axis], hi[axis] = slice(0, n - k), slice(k, n)
            lo_t, hi_t = tuple(lo), tuple(hi)
            np.minimum(out[lo_t], g[hi_t] + f, out=out[lo_t])  # cell j = i + k
            np.minimum(out[hi_t], g[lo_t] + f, out=out[hi_t])  # cell j = i - k
        g = np.minimum(out, cap)
    return np.sqrt(g)


def distance_grid(octree: Octree) -> DistanceGrid | None:
    """The octree's `DistanceGrid`, cached; None if too big.

    Each value is the larger of two lower bounds on the distance from the cell's centre
    to the voxels' cubes: the exact one within `CUBE_WINDOW` cells
    (`_cube_distance_transform`), and the Euclidean distance transform to the voxels'
    centres less a voxel's half diagonal (any distance).
    """
    if octree in _GRIDS:
        return _GRIDS[octree]
    h = octree.resolution
    keys = np.round(octree.centres / h - 0.5).astype(np.int64)  # voxel k spans [k h, (k+1) h]
    lo, hi = keys.min(axis=0) - 1, keys.max(axis=0) + 1
    dims = hi - lo + 1
    grid = None
    if int(np.prod(dims)) <= MAX_GRID_CELLS:
        free = np.ones(tuple(dims), dtype=bool)
        k = keys - lo
        free[k[:, 0], k[:, 1], k[:, 2]] = False
        from scipy import ndimage  # scipy only for occupancy grids

        d = ndimage.distance_transform_edt(free, sampling=h) - K.HALF_DIAGONAL * h
        d = np.maximum(d, h * _cube_distance_transform(free))
        grid = DistanceGrid(lo * h, h, dims, np.ascontiguousarray(d, dtype=float).reshape(-1))
    _GRIDS[octree] = grid
    return grid


_PROOF_GRIDS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # Octree -> {extent: ...}


def proof_grid(octree: Octree, extent: float) -> np.ndarray | None:
    """Distances [m] from the octree's grid cells to its wide voxel sets; None without a grid.

    Per cell of its `DistanceGrid` (flattened alike), the distance from the cell's
    centre to the nearest centre of a voxel whose connected set of voxels spans more
    than `extent` [m] along an axis (inf where there is none). Cached.

    Touching cubes (faces, edges or corners) form one connected solid; one that spans
    more than a link's bounding sphere's diameter cannot lie inside the link, so where
    an inner sphere overlaps one of its cubes, the set crosses the link's surface: the
    exact check (the mesh's triangles against the cubes) finds a collision there.
    """
    grid = distance_grid(octree)
    if grid is None:
        return None
    held = _PROOF_GRIDS.setdefault(octree, {})
    if extent in held:
        return held[extent]
    from scipy import ndimage  # scipy only for occupancy grids

    h = octree.resolution
    dims = tuple(int(n) for n in grid.dims)
    occupied = (grid.distances == 0.0).reshape(dims)
    labels, n = ndimage.label(occupied, structure=np.ones((3, 3, 3), dtype=bool))
    wide = np.zeros(n + 1, dtype=bool)
    for i, sl in enumerate(ndimage.find_objects(labels), start=1):
        wide[i] = max(s.stop - s.start for s in sl) * h > extent
    keep = wide[labels]
    if keep.any():
        d = ndimage.distance_transform_edt(~keep, sampling=h).reshape(-1)
    else:
        d = np.full(int(np.prod(dims)), np.inf)
    held[extent] = np.ascontiguousarray(d, dtype=float)
    return held[extent]


def _octree_entry(
    octree: Octree, pose: np.ndarray, grid: DistanceGrid | None
) -> tuple[int, np.ndarray, np.ndarray]:
    """(kind, world box lo, hi) of an octree at `pose`: GRID where its distance grid exists.

    Else BOUNDED: known by its box only (`kernels.point_obstacle` says -inf near it).
    """
    lo, hi = octree.lower, octree.upper
    R = pose[:3, :3]
    centre = R @ (0.5 * (lo + hi)) + pose[:3, 3]
    wlo, whi = _world_box(K.BOX, R, centre, 0.5 * (hi - lo))  # the voxels' oriented box
    return (K.GRID if grid is not None else K.BOUNDED), wlo, whi


def _z3(*v: float) -> np.ndarray:
    return np.array([*v, *([0.0] * (3 - len(v)))], dtype=float)


_OBSTACLE: ShapeTable = ShapeTable(
    "sphere-level obstacle",
    {
        Box: lambda s: (K.BOX, 0.5 * np.asarray(s.size, dtype=float)),
        Sphere: lambda s: (K.SPHERE, _z3(s.radius)),
        Cylinder: lambda s: (K.CYLINDER, _z3(s.radius, 0.5 * s.length)),
        Mesh: lambda s: None,  # bounded by its box: see _mesh_box
        Octree: lambda s: K.GRID,  # a distance grid (or its box only): see _octree_entry
    },
)


def _world_box(kind: int, R: np.ndarray, t: np.ndarray, size: np.ndarray):
    """(lo, hi) of an axis-aligned world box containing the obstacle."""
    if kind == K.SPHERE:
        half = np.full(3, size[0])
    elif kind == K.BOX:
        half = np.abs(R) @ size
    else:  # cylinder along the local z axis
        r, h = size[0], size[1]
        half = np.abs(R[:, 2]) * h + r * np.sqrt(np.maximum(1.0 - R[:, 2] ** 2, 0.0))
    return t - half - 1e-12, t + half + 1e-12


def _pose_columns(row, R, t, size, lo, hi) -> None:
    """Write an obstacle's pose, size and world box into its row of `of` (`kernels`)."""
    row[K.OF_ROTATION : K.OF_ROTATION + 9] = np.asarray(R).reshape(-1)
    row[K.OF_TRANSLATION : K.OF_TRANSLATION + 3] = t
    row[K.OF_SIZE : K.OF_SIZE + 3] = size
    row[K.OF_BOX_LO : K.OF_BOX_LO + 3], row[K.OF_BOX_HI : K.OF_BOX_HI + 3] = lo, hi


def obstacle_table(
    world: World, proof_extent: float = np.inf
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(of (K, OF_COLUMNS), ot (K,), og, solid (K,) bool, diameter (K,)) of the obstacles.

    `og` holds the distance grids of the octrees, one after the other, each followed by
    its `proof_grid` for `proof_extent` [m] (none at infinity: OF_PROOF_START is -1).
    """
    n = len(world.obstacles)
    of = np.zeros((n, K.OF_COLUMNS))
    ot = np.zeros(n, dtype=np.int64)
    solid = np.zeros(n, dtype=bool)
    diameter = np.zeros(n)
    grids: list[np.ndarray] = []
    start = 0
    for k, o in enumerate(world.obstacles):
        entry = _OBSTACLE(o.shape, f"obstacle '{o.name}'")
        if entry == K.GRID:
            octree = o.shape
            assert isinstance(octree, Octree)  # the one shape the table maps to GRID
            grid = distance_grid(octree)
            kind, wlo, whi = _octree_entry(octree, o.pose, grid)
            half = 0.5 * (octree.upper - octree.lower)
            _pose_columns(of[k], o.pose[:3, :3], o.pose[:3, 3], half, wlo, whi)
            if grid is not None:
                of[k, K.OF_GRID_CORNER : K.OF_GRID_CORNER + 3] = grid.corner
                of[k, K.OF_GRID_CELL] = grid.cell
                of[k, K.OF_GRID_DIMS : K.OF_GRID_DIMS + 3] = grid.dims
                of[k, K.OF_GRID_START] = start
                grids.append(grid.distances)
                start += len(grid.distances)
                of[k, K.OF_PROOF_START] = -1.0
                if np.isfinite(proof_extent):
                    of[k, K.OF_PROOF_START] = start
                    proof = proof_grid(octree, float(proof_extent))
                    assert proof is not None  # None only without a distance grid
                    grids.append(proof)
                    start += len(grid.distances)
            ot[k] = kind
            diameter[k] = 2.0 * float(np.linalg.norm(half))
            continue
        if entry is None:
            kind, R, t, size = _mesh_box(o)
        else:
            kind, size = entry
            R, t = o.pose[:3, :3], o.pose[:3, 3]
            solid[k] = True
        R, t, size = np.asarray(R), np.asarray(t), np.asarray(size)
        _pose_columns(of[k], R, t, size, *_world_box(kind, R, t, size))
        ot[k] = kind
        if kind == K.BOX:
            diameter[k] = 2.0 * float(np.linalg.norm(size))
        elif kind == K.SPHERE:
            diameter[k] = 2.0 * size[0]
        else:
            diameter[k] = 2.0 * float(np.hypot(size[0], size[1]))
    og = np.concatenate(grids) if grids else np.zeros(1)
    return of, ot, og, solid, diameter


def _writable(a: np.ndarray) -> np.ndarray:
    """`a` as a writable float array (a copy only if needed).

    numba compiles a kernel once per array type and a read-only array is another type:
    the compiled planner passes writable fractions, so the Python side does too.
    """
    a = np.asarray(a, dtype=float)
    return a if a.flags.writeable else a.copy()


class HierarchicalChecker(CollisionChecker, PairClearance, CompiledDecisions):
    """Sphere covers first, the exact coal check (`CoalChecker`) only for what they leave open.

    Answers exactly as the exact check would (its spheres only ever prove answers), with
    the same pairs, listed robot-obstacle pairs first (the order the decisions try them:
    most collisions are there). Offers every tier of the collision contract; certified
    motion runs compiled (`kernels.certify_motion`). Counters: `decided_free`,
    `decided_colliding`, `exact_checks`.
    """

    backend = "coal"

    def __init__(
        self,
        robot: Robot,
        world: World,
        *,
        convex_hulls: bool = False,
        settings: HierarchySettings | None = None,
    ):
        listed = body_pairs(robot, world)
        pairs = [p for p in listed if p.b_is_obstacle] + [p for p in listed if not p.b_is_obstacle]
        self.exact = CoalChecker(robot, world, convex_hulls=convex_hulls, pairs=pairs)
        super().__init__(robot, world, pairs)
        self.settings = settings or HierarchySettings()
        self.spheres = RobotSpheres.of(robot, self.settings.spheres)
        s = self.spheres
        # voxel sets wider than every link's bounding sphere prove collisions (`proof_grid`)
        extent = 2.0 * float(s.gb[:, K.RADIUS].max()) if len(s.gb) else np.inf
        self.of, self.ot, self.og, solid_obstacle, diameter = obstacle_table(world, extent)
        pr = np.zeros((len(self.pairs), 4), dtype=np.int64)
        for k, p in enumerate(self.pairs):
            proof = False
            if p.b_is_obstacle and solid_obstacle[p.b]:
                proof = bool(s.solid[p.a] or diameter[p.b] > 2.0 * s.bound_radius(p.a))
            elif p.b_is_obstacle and self.ot[p.b] == K.GRID:
                proof = self.of[p.b, K.OF_PROOF_START] >= 0.0
            pr[k, K.PR_A], pr[k, K.PR_B] = p.a, p.b
            pr[k, K.PR_OBSTACLE], pr[k, K.PR_PROOF] = int(p.b_is_obstacle), int(proof)
        self.pr = pr
        # pairs with a voxel obstacle that has a distance grid: coal's distance to an
        # octree costs milliseconds, a margin query tens of microseconds (`_distances`)
        self._grid_pairs = np.array(
            [p.b_is_obstacle and self.ot[p.b] == K.GRID for p in self.pairs], dtype=bool
        )
        self._any_grid = bool(self._grid_pairs.any())
        self._sp, self._ix = s.packed
        nf, nb = K.scratch_sizes(len(s.jf), len(s.so), len(s.go), len(s.gb))
        self._wf = np.zeros(nf)
        self._wb = np.zeros(nb, dtype=np.bool_)
        self._zero = np.zeros(len(self.pairs))
        self._no_exact_budget = K.no_exact_budget()
        self._scratch = np.empty(len(self.pairs))
        self._undecided = np.zeros(64, dtype=np.int64)
        self._opened = np.zeros((64, len(self.pairs)))
        self._one = np.zeros((1, robot.dof))
        self._one_out = np.zeros(1, dtype=np.int64)
        self.decided_free = 0
        self.decided_colliding = 0
        self.exact_checks = 0
        self._warm_up()

    @property
    def _args(self) -> tuple:
        s = self.spheres
        return s.jf, s.ji, self._sp, self._ix, self.of, self.ot, self.og

    @property
    def decide_arrays(self) -> tuple:
        """The arrays `kernels.decide_motion` takes after (qa, d, ts), and its `bound` scratch.

        In the order (jf, ji, sp, ix, of, ot, og, pr, wf, wb, need, bound): for compiled
        callers that decide motions themselves (`planner.planning.rrt_connect`).
        """
        return (*self._args, self.pr, self._wf, self._wb, self._zero, self._scratch)

    def _warm_up(self) -> None:
        """Run every kernel once, outside any timed call.

        The first call of a process loads (or, on a new machine, compiles) a kernel, once
        per argument types: a checker whose arrays have the types of one already warmed
        skips it.
        """
        kinds = tuple(_kind(a) for a in self.decide_arrays)
        if kinds in _WARM_TYPES:
            return
        q = self.robot.space.neutral()
        self.decide_states(np.vstack([q, q]))
        self.motion_states_valid(q, np.zeros_like(q), np.array([1.0, 0.5]))
        self.clearance_bounds(q)
        self.certify_motion(q, q, CertificateRule())
        callback.warm_up(self)
        self.checks = self.decided_free = self.decided_colliding = self.exact_checks = 0
        _WARM_TYPES.add(kinds)

    # -- state validity ------------------------------------------------------------------

    def decide_states(self, Q: np.ndarray) -> np.ndarray:
        """Sphere-level verdicts (N,) of states Q (N, dof): FREE, UNDECIDED, or COLLIDES.

        Stops after the first COLLIDES; the rows after it stay UNDECIDED.
        """
        out = np.zeros(len(Q), dtype=np.int64)
        Q = np.ascontiguousarray(Q, dtype=float)
        K.decide_many(Q, self._zero, *self._args, self.pr, self._wf, self._wb, self._scratch, out)
        return out

    def is_valid(self, q: np.ndarray) -> bool:
        """True if `q` is collision-free: spheres first, the exact check where they cannot tell."""
        self.checks += 1
        Q, out = self._one, self._one_out
        Q[0] = q
        bound = np.empty(len(self.pairs))
        K.decide_many(Q, self._zero, *self._args, self.pr, self._wf, self._wb, bound, out)
        v = out[0]
        if v == K.FREE:
            self.decided_free += 1
            return True
        if v == K.COLLIDES:
            self.decided_colliding += 1
            return False
        return self.open_valid(q, K.PROVEN - bound)

    def open_pairs(self, q: np.ndarray) -> tuple[int, np.ndarray]:
        """The spheres' verdict at q and the pairs they leave open (empty unless UNDECIDED)."""
        bound = np.empty(len(self.pairs))
        out = np.zeros(1, dtype=np.int64)
        Q = np.ascontiguousarray(np.asarray(q, dtype=float)[None])
        K.decide_many(Q, self._zero, *self._args, self.pr, self._wf, self._wb, bound, out)
        v = int(out[0])
        if v != K.UNDECIDED:
            return v, np.zeros(0, dtype=np.int64)
        return v, _deepest_first(K.PROVEN - bound)

    def open_valid(self, q: np.ndarray, opened: np.ndarray) -> bool:
        """The exact check of only the pairs `opened` marks (> 0), the largest mark first.

        `opened` comes from the spheres at q itself (`kernels.open_pairs`): the pairs they
        left open (the others are proven apart), valued by how far their spheres overlap.
        """
        self.exact_checks += 1
        return self.exact.pairs_valid(q, _deepest_first(opened))

    def exact_is_valid(self, q: np.ndarray) -> bool:
        """The exact check alone, of every pair (no sphere level)."""
        self.checks += 1
        self.exact_checks += 1
        return self.exact.is_valid(q)

    def motion_states_valid(self, qa: np.ndarray, d: np.ndarray, ts: np.ndarray) -> bool:
        """True if every state qa + t d, t in ts (in order), is collision-free.

        One kernel call decides the states at the sphere level (stopping at a proven
        collision); the ones it leaves open go to the exact check of the pairs left open
        at each, in order.
        """
        n = len(ts)
        if len(self._undecided) < n:
            self._undecided = np.zeros(2 * n, dtype=np.int64)
            self._opened = np.zeros((2 * n, len(self.pairs)))
        done, m = K.decide_motion(
            np.asarray(qa, dtype=float),
            np.asarray(d, dtype=float),
            _writable(ts),
            self._zero,
            *self._args,
            self.pr,
            self._wf,
            self._wb,
            self._scratch,
            self._undecided,
            self._opened,
        )
        self.checks += done
        if m < 0:
            self.decided_colliding += 1
            self.decided_free += done - 1
            return False
        self.decided_free += done - m
        for i, k in enumerate(self._undecided[:m]):
            if not self.open_valid(qa + ts[k] * d, self._opened[i]):
                return False
        return True

    # -- pair clearance --------------------------------------------------------------------

    def clearance_bounds(
        self, q: np.ndarray, need: np.ndarray | None = None, cap: float = np.inf
    ) -> np.ndarray:
        """Lower bounds (npairs,) [m] on every pair's distance at `q` (negative: spheres overlap).

        A pair is refined to its spheres only where its coarser bound is below `need`
        (default: everywhere) and `cap`; the result is a fresh array.
        """
        self.checks += 1
        out = np.empty(len(self.pairs))
        need = self._zero + np.inf if need is None else np.asarray(need, dtype=float)
        q = np.asarray(q, dtype=float)
        K.bounds(q, need, float(cap), *self._args, self.pr, self._wf, self._wb, out)
        return out

    def is_valid_with_margins(
        self, q: np.ndarray, margins: np.ndarray, *, exact: bool = False
    ) -> bool:
        """True if every pair k is at least `margins[k]` [m] apart at `q`.

        The sphere bounds answer where they can; the coal query (hulls, or meshes with
        `exact=True`) where they cannot.
        """
        if (self.clearance_bounds(q, margins) >= margins).all():
            return True
        self.exact_checks += 1
        return self.exact.is_valid_with_margins(q, margins, exact=exact)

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
        """Sphere bounds, then the exact level (`PairClearance.clearances`).

        The same steps as the compiled certificate takes at each state
        (`kernels.certify_motion`): with `finish`, `kernels.finish`'s distance queries;
        else, where the spheres leave the state undecided, the exact check of the pairs
        they left open at it.
        """
        self.checks += 1
        q = np.asarray(q, dtype=float)
        need = np.asarray(need, dtype=float)
        cap = self.settings.refine_cap
        v = K.bounds(q, need, cap, *self._args, self.pr, self._wf, self._wb, c)
        if v == K.COLLIDES:
            return False
        if finish:
            if not self._finish(q, need, c, exact_margin):
                return False
        elif v == K.UNDECIDED and decide:
            if not self.open_valid(q, _open_marks(need, c)):
                return False
        np.maximum(c, 0.0, out=c)
        return True

    def _finish(self, q: np.ndarray, need: np.ndarray, c: np.ndarray, exact_margin: float) -> bool:
        """`kernels.finish` in Python: hull distances, exact checks, exact distances."""
        asked = ((need > 0.0) & (c < need)) | ((need >= 0.0) & (c < K.PROVEN))
        if not asked.any():
            return True
        idx = np.flatnonzero(asked)
        wanted = np.maximum(need[idx], 2.0 * K.PROVEN)
        c[idx] = np.maximum(c[idx], self._distances(q, idx, wanted, exact=False))
        marks = _open_marks(need, c)
        if (marks > 0.0).any() and not self.open_valid(q, marks):
            return False
        short = (need > 0.0) & (c < need) & ((need <= exact_margin) | (c < K.PROVEN))
        if short.any():
            idx = np.flatnonzero(short)
            c[idx] = np.maximum(c[idx], self._distances(q, idx, need[idx], exact=True))
        return True

    def _distances(
        self, q: np.ndarray, pairs: np.ndarray, wanted: np.ndarray, *, exact: bool
    ) -> np.ndarray:
        """Lower bounds on the distances of `pairs` (hulls, or the exact geometry).

        `wanted` (> 0) is the clearance each pair is asked for. A pair with a gridded
        voxel obstacle gets a margin query at it (`CoalChecker.pairs_margin_bounds`:
        `wanted` or -inf) instead of a distance query, which costs milliseconds there.
        """
        self.exact_checks += 1
        grid = self._grid_pairs[pairs] if self._any_grid else None  # no lookup without voxels
        if grid is None or not grid.any():
            return self.exact.pairs_distance_bounds(q, pairs, exact=exact)
        out = np.empty(len(pairs))
        out[grid] = self.exact.pairs_margin_bounds(q, pairs[grid], wanted[grid], exact=exact)
        if not grid.all():
            rest = ~grid
            out[rest] = self.exact.pairs_distance_bounds(q, pairs[rest], exact=exact)
        return out

    def clearance(self, q: np.ndarray) -> float:
        """The smallest exact distance [m] over all checked pairs at `q`."""
        return self.exact.clearance(q)

    # -- certified motion, compiled ------------------------------------------------------

    def certify_motion(
        self,
        qa: np.ndarray,
        qb: np.ndarray,
        rule: CertificateRule,
        *,
        deadline: float | None = None,
        trace: bool = False,
    ) -> MotionVerdict:
        """`kernels.certify_motion`: the rule of `certificate.advance`, compiled.

        Each state it bounds counts as a check. The kernel has no deadline: a certificate
        ends after at most about log2(motion / tolerance) levels of splitting.
        """
        qa = np.ascontiguousarray(qa, dtype=float)
        d = np.ascontiguousarray(self.robot.space.difference(qa, np.asarray(qb, dtype=float)))
        handoff = rule.handoff if rule.finishes else 0.0
        with callback.registered(self) as token:
            status, t, T, C = K.certify_motion(
                qa,
                d,
                self.motion_weights,
                float(rule.tolerance),
                float(handoff),
                float(self.settings.refine_cap),
                *self._args,
                self.pr,
                self._wf,
                self._wb,
                int(token),
                float(rule.exact_margin),
                K.NO_STATE_BUDGET,
                self._no_exact_budget,
            )
        self.checks += len(T)
        collides = status == K.COLLIDES
        return MotionVerdict(
            not collides,
            float(t) if collides else None,
            qa + t * d if collides else None,
            "",
            len(T),
            T if trace else None,
            C if trace else None,
        )

    # -- the exact call back of compiled code ----------------------------------------------

    def exact_query(self, kind: int, q: np.ndarray, marks: np.ndarray, pairs: np.ndarray) -> int:
        """The exact level's answer to a compiled call back (`callback`)."""
        if kind == callback.OPEN_VALID:  # `pairs` deepest overlap first, as `open_valid`
            self.exact_checks += 1
            return int(self.exact.pairs_valid(q, pairs))
        if kind == callback.VALID:
            self.exact_checks += 1
            return int(self.exact.is_valid(q))
        exact = kind == callback.EXACT_DISTANCES
        marks[pairs] = self._distances(q, pairs, marks[pairs], exact=exact)
        return 1

    def colliding_pairs(self, q: np.ndarray) -> list[tuple[str, str]]:
        """Names of every colliding pair at `q` (the exact check's answer)."""
        return self.exact.colliding_pairs(q)


def _deepest_first(overlap: np.ndarray) -> np.ndarray:
    """Indices of the pairs with overlap > 0, the largest first (a collision shows early)."""
    i = np.flatnonzero(overlap > 0.0)
    if len(i) < 2:
        return i
    return i[np.argsort(-overlap[i], kind="stable")]


def _open_marks(need: np.ndarray, c: np.ndarray) -> np.ndarray:
    """`kernels.open_valid`'s marks: PROVEN - c where a pair is not proven apart, else 0."""
    return np.where((need >= 0.0) & (c < K.PROVEN), K.PROVEN - c, 0.0)


def world_sphere_centres(spheres: RobotSpheres, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(outer centres (S, 3) in the world at q, radii (S,)): for tests and viewers."""
    J = spheres.jf.shape[0]
    Rw, tw = np.empty((J, 3, 3)), np.empty((J, 3))
    K.forward_kinematics(np.asarray(q, dtype=float), spheres.jf, spheres.ji, Rw, tw)
    out = np.empty((len(spheres.so), 3))
    K.place(spheres.so, Rw, tw, out)
    return out, spheres.so[:, 3].copy()


__all__ = [
    "HierarchicalChecker",
    "HierarchySettings",
    "RobotSpheres",
    "joint_table",
    "obstacle_table",
    "world_sphere_centres",
]
