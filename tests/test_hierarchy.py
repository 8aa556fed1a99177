"""The sphere hierarchy proves only true answers: covers contain, inner spheres lie inside.

Independent truth: sampled points of every triangle (not only vertices), trimesh's signed
distance, Pinocchio's forward kinematics, coal's exact verdicts and pair distances, and
python-fcl's re-check of paths.
"""

from __future__ import annotations

import os

import coal
import numpy as np
import pinocchio as pin
import pytest
import trimesh

from planner.collision import (
    CertificateRule,
    CoalChecker,
    HierarchicalChecker,
    kernels,
    make_checker,
)
from planner.collision.certificate import advance, segment
from planner.collision.hierarchy import RobotSpheres, obstacle_table, world_sphere_centres
from planner.collision.sphere_cover import split_triangles
from planner.collision.spheres import SphereSettings, cached_spheres, geometry_key, mesh_triangles
from planner.io.scene import load_scene
from planner.model.robot import Robot
from planner.model.spatial import pose_from_xyz_rpy
from planner.planning import plan, recheck_path
from planner.planning.motion import CertifiedSegmentValidator
from planner.world import Box, Cylinder, Obstacle, Sphere, World
from tests.conftest import SCENES, bounded


@pytest.fixture(scope="module")
def shelf():
    return load_scene(os.path.join(SCENES, "panda_shelf.yaml"))


@pytest.fixture(scope="module")
def baxter():
    return load_scene(os.path.join(SCENES, "baxter_shelf.yaml"))


def _points_on(triangles: np.ndarray, per: int, rng) -> np.ndarray:
    """`per` random points on each triangle (T, 3, 3), corners and edge midpoints included."""
    w = rng.dirichlet([1.0, 1.0, 1.0], size=(len(triangles), per))
    fixed = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, 0.5, 0], [0, 0.5, 0.5], [0.5, 0, 0.5]])
    w = np.concatenate([w, np.broadcast_to(fixed, (len(triangles), 6, 3))], axis=1)
    return np.einsum("tkv,tvc->tkc", w, triangles).reshape(-1, 3)


def _inside_any(points: np.ndarray, centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
    d = np.linalg.norm(points[:, None, :] - centres[None], axis=2) - radii[None]
    return (d <= 1e-9).any(axis=1)


@pytest.mark.parametrize("name", ["panda", "baxter"])
def test_outer_spheres_contain_every_point_of_every_triangle(name, rng):
    robot = Robot.from_name(name)
    for g in robot.collision_model.geometryObjects:
        s = cached_spheres(g.geometry)
        geom = g.geometry
        if isinstance(geom, coal.BVHModelBase):
            V, F = mesh_triangles(geom)
            tris = V[F]
        elif isinstance(geom, coal.Box):
            m = trimesh.creation.box(extents=2 * np.asarray(geom.halfSide))
            # a solid: points inside it too, not only on its faces
            inner = rng.uniform(-1, 1, (400, 3)) * np.asarray(geom.halfSide)
            assert _inside_any(inner, s.outer_centres, s.outer_radii).all(), g.name
            tris = m.vertices[m.faces]
        elif isinstance(geom, coal.Cylinder):
            r, h = float(geom.radius), float(geom.halfLength)
            u = rng.uniform(0, 1, 2000)
            a = rng.uniform(0, 2 * np.pi, 2000)
            pts = np.column_stack(
                [r * np.sqrt(u) * np.cos(a), r * np.sqrt(u) * np.sin(a), rng.uniform(-h, h, 2000)]
            )
            rim = np.column_stack([r * np.cos(a), r * np.sin(a), np.where(a > np.pi, h, -h)])
            assert _inside_any(np.vstack([pts, rim]), s.outer_centres, s.outer_radii).all(), g.name
            continue
        elif isinstance(geom, coal.Sphere):
            assert s.outer_radii[0] >= geom.radius
            continue
        else:
            continue
        pts = _points_on(split_triangles(tris, 0.02), 4, rng)
        assert _inside_any(pts, s.outer_centres, s.outer_radii).all(), g.name


def test_inner_spheres_lie_inside_the_mesh():
    robot = Robot.from_name("panda")
    checked = 0
    for g in robot.collision_model.geometryObjects:
        s = cached_spheres(g.geometry)
        if not len(s.inner_radii) or not isinstance(g.geometry, coal.BVHModelBase):
            continue
        V, F = mesh_triangles(g.geometry)
        mesh = trimesh.Trimesh(V, F, process=True)
        assert mesh.is_watertight, g.name  # inner spheres are only made for closed meshes
        depth = trimesh.proximity.signed_distance(mesh, s.inner_centres)  # > 0 inside
        assert np.all(depth > s.inner_radii), g.name
        checked += 1
    assert checked >= 5


def test_covers_are_cached_by_content_and_read_back_equal(tmp_path, monkeypatch):
    monkeypatch.setenv("PLANNER_CACHE", str(tmp_path))
    robot = Robot.from_name("panda")
    geom = robot.collision_model.geometryObjects[8].geometry  # the hand
    settings = SphereSettings(max_spheres=16)
    first = cached_spheres(geom, settings)
    files = list((tmp_path / "spheres").glob("*.npz"))
    assert len(files) == 1 and files[0].stem == geometry_key(geom, settings)
    again = cached_spheres(geom, settings)
    np.testing.assert_array_equal(first.outer_centres, again.outer_centres)
    assert geometry_key(geom, settings) != geometry_key(geom, SphereSettings(max_spheres=17))


@pytest.mark.parametrize("name", ["panda", "tiago", "pr2"])
def test_kernel_forward_kinematics_matches_pinocchio(name, rng):
    robot = Robot.from_name(name)  # tiago: a prismatic torso; pr2: continuous joints
    spheres = RobotSpheres.of(robot)
    data = robot.model.createData()
    for _ in range(5):
        q = robot.space.random_configuration(rng)
        centres, _ = world_sphere_centres(spheres, q)
        pin.forwardKinematics(robot.model, data, robot.space.q_pin(q))
        for k in rng.choice(len(spheres.so), 20):
            j = int(spheres.so[k, 4])
            expected = data.oMi[j].act(spheres.so[k, :3])
            np.testing.assert_allclose(centres[k], expected, atol=1e-12)


def _random_world(rng) -> World:
    obstacles = []
    for i in range(12):
        pose = pose_from_xyz_rpy(
            rng.uniform([-0.2, -0.7, 0.0], [0.9, 0.7, 1.0]), rng.uniform(-3, 3, 3)
        )
        shape = [
            Box(tuple(rng.uniform(0.03, 0.5, 3))),
            Sphere(float(rng.uniform(0.02, 0.15))),
            Cylinder(float(rng.uniform(0.02, 0.1)), float(rng.uniform(0.05, 0.6))),
        ][i % 3]
        obstacles.append(Obstacle(f"o{i}", shape, pose))
    return World(tuple(obstacles))


def test_every_sphere_verdict_agrees_with_the_exact_check(panda, rng):
    world = _random_world(rng)
    h = HierarchicalChecker(panda, world)
    exact = CoalChecker(panda, world)
    counts = {kernels.FREE: 0, kernels.COLLIDES: 0, kernels.UNDECIDED: 0}
    for _ in range(1500):
        q = panda.space.random_configuration(rng)
        v = int(h.decide_states(q[None])[0])
        counts[v] += 1
        if v == kernels.FREE:
            assert exact.is_valid(q)
        elif v == kernels.COLLIDES:
            assert not exact.is_valid(q)
        assert h.is_valid(q) == exact.is_valid(q)
    assert counts[kernels.FREE] > 100 and counts[kernels.COLLIDES] > 20  # both levels decide


def test_the_exact_check_of_the_open_pairs_agrees_with_the_whole_check(shelf, baxter):
    """States near the shelf, where the spheres leave pairs open: checking only those pairs
    (hulls, then meshes) answers as python-fcl's whole check, state by state and motion
    by motion."""
    for spec in (shelf, baxter):
        robot, world, problem = spec.robot, spec.world, spec.problem
        h = HierarchicalChecker(robot, world)
        fcl = make_checker(robot, world, "python-fcl")
        rng = np.random.default_rng(11)
        undecided = colliding = 0
        for k in range(1000):
            q0 = problem.goal.q if k % 2 else problem.start
            q = np.clip(q0 + rng.normal(0, 0.2, robot.dof), robot.space.lower, robot.space.upper)
            if h.decide_states(q[None])[0] != kernels.UNDECIDED:
                continue
            undecided += 1
            expected = fcl.is_valid(q)
            colliding += not expected
            assert h.is_valid(q) == expected
            assert h.exact.pairs_valid(q, np.arange(len(h.pairs))) == expected
            d = rng.normal(0, 0.05, robot.dof)
            ts = np.linspace(0.0, 1.0, 9)[1:]
            moved = [np.clip(q + t * d, robot.space.lower, robot.space.upper) for t in ts]
            if all(np.array_equal(m, q + t * d) for m, t in zip(moved, ts, strict=True)):
                assert h.motion_states_valid(q, d, ts) == all(fcl.is_valid(m) for m in moved)
        assert undecided >= 40 and 0 < colliding < undecided, (undecided, colliding)


def test_bounds_are_lower_bounds_of_the_exact_pair_distances(panda, rng):
    world = _random_world(rng)
    h = HierarchicalChecker(panda, world)
    gm, gd = h.exact.geometry_model, h.exact.geometry_data
    for _ in range(60):
        q = panda.space.random_configuration(rng)
        if not h.exact.is_valid(q):
            continue
        bounds = h.clearance_bounds(q)
        pin.computeDistances(panda.model, panda.model.createData(), gm, gd, panda.space.q_pin(q))
        exact = np.array([r.min_distance for r in gd.distanceResults])
        assert np.all(bounds <= exact + 1e-9)


def test_certified_motions_pass_a_dense_recheck(shelf):
    robot, world = shelf.robot, shelf.world
    h = HierarchicalChecker(robot, world)
    v = CertifiedSegmentValidator(robot, h, CertificateRule(1e-4))
    rng = np.random.default_rng(3)
    free = 0
    fcl = make_checker(robot, world, "python-fcl")
    for _ in range(40):
        qa = shelf.problem.start + rng.normal(0, 0.3, robot.dof)
        qb = qa + rng.normal(0, 0.4, robot.dof)
        qa, qb = (
            np.clip(qa, robot.space.lower, robot.space.upper),
            np.clip(qb, robot.space.lower, robot.space.upper),
        )
        if not h.is_valid(qa) or not v.check(qa, qb):
            continue
        free += 1
        assert recheck_path(robot, world, np.array([qa, qb]), step=0.002, checker=fcl).valid
    assert free >= 5


def _python_certificate(h, qa, qb, rule):
    """The rule of `certificate.advance` on the hierarchy's Python clearances."""
    d = h.robot.space.difference(qa, qb)
    rate = h.motion_weights @ np.abs(d)
    return advance(segment(qa, d), 1.0, rate, h.clearances, rule, trace=True)


def test_the_compiled_certificate_agrees_with_the_rule_interval_by_interval(shelf):
    """Near the shelf the spheres leave intervals open and the exact level is called back:
    the compiled certificate bounds the same states, in the same order, to the same
    clearances as the Python rule on the same checker, and every motion either certifies
    passes a dense python-fcl re-check."""
    robot, world = shelf.robot, shelf.world
    h = HierarchicalChecker(robot, world)
    rule = CertificateRule(1e-4)
    fcl = make_checker(robot, world, "python-fcl")
    rng = np.random.default_rng(5)
    compared = certified = called = 0
    for _ in range(60):
        qa = shelf.problem.goal.q + rng.normal(0, 0.15, robot.dof)
        qb = qa + rng.normal(0, 0.3, robot.dof)
        qa, qb = (
            np.clip(qa, robot.space.lower, robot.space.upper),
            np.clip(qb, robot.space.lower, robot.space.upper),
        )
        if not h.is_valid(qa):
            continue
        before = h.exact_checks
        compiled = h.certify_motion(qa, qb, rule, trace=True)
        called += h.exact_checks > before
        python = _python_certificate(h, qa, qb, rule)
        assert compiled.certified == python.certified
        assert compiled.t == python.t
        np.testing.assert_array_equal(compiled.trace_t, python.trace_t)
        rows = len(compiled.trace_t) - compiled.collides  # a colliding state's bounds are partial
        np.testing.assert_allclose(
            compiled.trace_c[:rows], python.trace_c[:rows], rtol=0, atol=1e-12
        )
        compared += 1
        certified += compiled.certified
        if compiled.certified:
            assert recheck_path(robot, world, np.array([qa, qb]), step=0.002, checker=fcl).valid
    assert compared >= 20 and certified >= 5 and called >= 5


def test_an_exact_check_after_another_state_answers_for_its_own_state(shelf):
    """States the spheres leave undecided and that collide on the meshes: the exact check
    of such a state, and the certificate of a motion ending there, find the collision
    whatever state was checked just before (no pair set is carried over)."""
    robot, world, problem = shelf.robot, shelf.world, shelf.problem
    h = HierarchicalChecker(robot, world)
    fcl = make_checker(robot, world, "python-fcl")
    rng = np.random.default_rng(0)
    states = []
    while len(states) < 50:
        q = robot.space.random_configuration(rng)
        if h.decide_states(q[None])[0] == kernels.UNDECIDED and not fcl.is_valid(q):
            states.append(q)
    rule = CertificateRule(1e-4)
    for q in states:
        h.is_valid(problem.start)
        assert not h.exact_is_valid(q)
        h.is_valid(problem.start)
        assert not h.is_valid(q)
        verdict = h.certify_motion(problem.start, q, rule)
        assert verdict.collides and not verdict.certified
        assert not fcl.is_valid(verdict.state)


def test_obstacle_table_boxes_contain_their_obstacles(rng):
    world = _random_world(rng)
    of, ot, _, solid, diameter = obstacle_table(world)
    for k, o in enumerate(world.obstacles):
        pts = rng.uniform(-1, 1, (500, 3))
        if isinstance(o.shape, Box):
            local = pts * 0.5 * np.asarray(o.shape.size)
        elif isinstance(o.shape, Sphere):
            local = pts / np.linalg.norm(pts, axis=1)[:, None] * o.shape.radius
        else:
            local = pts * [o.shape.radius / 2, o.shape.radius / 2, o.shape.length / 2]
        world_pts = local @ o.pose[:3, :3].T + o.pose[:3, 3]
        assert np.all(world_pts >= of[k, 15:18] - 1e-9) and np.all(world_pts <= of[k, 18:21] + 1e-9)


def test_the_bundled_two_arm_scene_plans_a_verified_path(baxter):
    r = plan(baxter.problem, bounded(seed=0))
    assert r.solved, r.message
    assert baxter.robot.dof == 14
    assert recheck_path(baxter.robot, baxter.world, r.path, step=0.005).valid


def test_distance_grid_bounds_the_distance_to_every_voxel(rng):
    """The grid level's bound never exceeds the true distance to the nearest voxel cube."""
    from planner.collision import kernels as K
    from planner.world import Octree
    from planner.world.octomap import voxel_centres

    res = 0.03
    centres = voxel_centres(rng.uniform(-0.2, 0.2, size=(60, 3)), res)
    pose = pose_from_xyz_rpy([0.4, -0.1, 0.3], rng.uniform(-3, 3, 3))
    world = World((Obstacle("cloud", Octree(centres, res), pose),))
    of, ot, og, _, _ = obstacle_table(world)
    assert ot[0] == K.GRID
    corner = of[0, K.OF_GRID_CORNER : K.OF_GRID_CORNER + 3]
    upper = corner + of[0, K.OF_GRID_CELL] * of[0, K.OF_GRID_DIMS : K.OF_GRID_DIMS + 3]
    slack, near, outside = [], [], []
    for p in rng.uniform([0.0, -0.5, -0.1], [0.8, 0.3, 0.7], size=(3000, 3)):
        local = (p - pose[:3, 3]) @ pose[:3, :3]
        gap = np.maximum(np.abs(local - centres) - res / 2, 0.0)
        truth = np.linalg.norm(gap, axis=1).min()  # to the nearest voxel cube
        bound = K.point_obstacle(p[0], p[1], p[2], of, ot, og, 0)
        assert bound <= truth + 1e-12, (p, bound, truth)
        slack.append(truth - bound)
        if truth > 3 * res:  # a useful bound: the slack is at most 3 half diagonals
            assert bound > 0.0, (p, bound, truth)
        if ((local < corner) | (local > upper)).any():
            outside.append(truth - bound)
        elif truth < 3 * res:
            near.append(truth - bound)
    assert np.median(slack) < 2.5 * res
    # in the grid, within the exact transform's reach, a point's cell holds the cubes'
    # distance at its centre c: the slack is at most 2 |p - c| (distances are 1-Lipschitz)
    assert len(near) > 100 and np.max(near) <= 2.0 * K.HALF_DIAGONAL * res + 1e-12
    # outside the grid, the bound at the projection onto its box adds to the gap
    assert len(outside) > 100 and np.median(outside) < 2.0 * res


def _vertex_distance(robot, g, placement: pin.SE3, o) -> float:
    """The smallest distance from geometry g's mesh vertices (world) to box obstacle o.

    The vertices lie on the mesh: an upper bound on the mesh's distance to the box.
    """
    V, _ = mesh_triangles(g.geometry)
    W = V @ placement.rotation.T + placement.translation
    L = (W - o.pose[:3, 3]) @ o.pose[:3, :3]  # into the box frame
    q = np.abs(L) - 0.5 * np.asarray(o.shape.size)
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    return float(np.min(outside + np.minimum(q.max(axis=1), 0.0)))


def test_distance_bounds_lie_below_the_mesh_distances(shelf):
    """The certificate's distance queries (hulls, meshes) never exceed a pair's distance.

    Independent truth: the distance of the mesh's own vertices, placed by Pinocchio's
    forward kinematics, to the box (numpy): the mesh is no farther than its vertices.
    """
    robot, world = shelf.robot, shelf.world
    h = HierarchicalChecker(robot, world)
    chk = h.exact
    pairs = np.array(
        [
            k
            for k, p in enumerate(chk.pairs)
            if p.b_is_obstacle
            and isinstance(world.obstacles[p.b].shape, Box)
            and isinstance(robot.collision_model.geometryObjects[p.a].geometry, coal.BVHModelBase)
        ]
    )
    data, cdata = robot.model.createData(), pin.GeometryData(robot.collision_model)
    rng = np.random.default_rng(11)
    near, compared = 0, 0
    for _ in range(60):
        q = np.clip(
            shelf.problem.goal.q + rng.normal(0, 0.2, robot.dof),
            robot.space.lower,
            robot.space.upper,
        )
        if not chk.is_valid(q):
            continue
        hull = chk.pairs_distance_bounds(q, pairs)
        mesh = chk.pairs_distance_bounds(q, pairs, exact=True)
        qp = robot.space.q_pin(q)
        pin.updateGeometryPlacements(robot.model, data, robot.collision_model, cdata, qp)
        for k, bh, bm in zip(pairs.tolist(), hull, mesh, strict=True):
            p = chk.pairs[k]
            g = robot.collision_model.geometryObjects[p.a]
            truth = _vertex_distance(robot, g, cdata.oMg[p.a], world.obstacles[p.b])
            assert bh <= truth + 1e-9 and bm <= truth + 1e-9, p.names
            assert bh <= bm + 1e-5, p.names  # the hull holds the mesh (to GJK's precision)
            compared += 1
            near += truth < 0.05
    assert compared >= 200 and near >= 5


def test_call_back_lists_the_marked_pairs_as_numpy_would():
    """The compiled listing handed to the exact level: deepest first for OPEN_VALID (ties
    in index order, as a stable sort), index order for the distance kinds."""
    from planner.collision import callback
    from planner.collision.hierarchy import _deepest_first

    rng = np.random.default_rng(7)
    for _ in range(200):
        P = int(rng.integers(1, 60))
        marks = np.where(rng.random(P) < 0.3, rng.choice([0.5, 1.0, 2.0], P), 0.0)
        marks[rng.random(P) < 0.1] = -1.0  # below zero: not marked
        listed = callback.marked_pairs(callback.OPEN_VALID, marks)
        assert np.array_equal(listed, _deepest_first(marks))
        for kind in (callback.DISTANCES, callback.EXACT_DISTANCES):
            assert np.array_equal(callback.marked_pairs(kind, marks), np.flatnonzero(marks > 0))
