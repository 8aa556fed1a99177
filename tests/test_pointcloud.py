"""Point clouds and octomaps: files read as they come, voxels conservative, the robot filtered."""

from __future__ import annotations

import io
import os

import numpy as np
import pytest
import yaml

from planner.collision import make_checker
from planner.collision.self_filter import self_filter
from planner.errors import SceneFileError
from planner.io import pointcloud as pc
from planner.io.scene import load_scene
from planner.planning import plan
from planner.planning.verify import recheck_path
from planner.world import Box, Obstacle, Octree, World, octree_from_points, surface_points
from planner.world.octomap import decode_binary, encode_binary, voxel_centres
from tests.conftest import SCENES, bounded, needs_mbm

SHELF = os.path.join(SCENES, "panda_shelf.yaml")


def _at(xyz) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = xyz
    return T


@pytest.fixture
def points(rng):
    return rng.uniform(-0.5, 0.5, size=(500, 3))


@pytest.mark.parametrize(
    "ext, text", [(".ply", False), (".ply", True), (".pcd", False), (".pcd", True)]
)
def test_ply_and_pcd_round_trip(tmp_path, points, ext, text):
    path = str(tmp_path / f"cloud{ext}")
    (pc.write_ply if ext == ".ply" else pc.write_pcd)(path, points, text=text)
    back = pc.read_points(path)
    np.testing.assert_allclose(back, points, atol=1e-6)  # float32 in the file


def test_npy(tmp_path, points):
    path = str(tmp_path / "cloud.npy")
    np.save(path, points)
    np.testing.assert_array_equal(pc.read_points(path), points)


@pytest.mark.parametrize(
    "name, content, words",
    [
        ("missing.ply", None, "not found"),
        ("empty.ply", b"", "cannot read"),
        ("garbage.pcd", b"\x00\x01 not a pcd at all", "cannot read"),
        ("cloud.xyz", b"0 0 0\n", ".ply"),
        ("flat.npy", "flat", "(N, 3)"),
        ("nan.npy", "nan", "NaN"),
        ("none.npy", "none", "no points"),
    ],
)
def test_bad_cloud_files_are_one_line_errors_naming_the_file(tmp_path, name, content, words):
    path = tmp_path / name
    if content == "flat":
        np.save(path, np.zeros(9))
    elif content == "nan":
        np.save(path, np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 1.0]]))
    elif content == "none":
        np.save(path, np.zeros((0, 3)))
    elif content is not None:
        path.write_bytes(content)
    with pytest.raises(SceneFileError) as e:
        pc.read_points(str(path))
    msg = str(e.value)
    assert str(path) in msg and words in msg and "\n" not in msg, msg


def test_big_clouds_report_progress(monkeypatch, rng):
    monkeypatch.setattr(pc, "PROGRESS_POINTS", 1000)
    monkeypatch.setattr(pc, "_CHUNK", 400)
    stream = io.StringIO()
    pts = rng.uniform(0, 1, size=(2000, 3))
    centres = pc.voxelise(pts, 0.1, "cloud.ply", stream=stream)
    np.testing.assert_array_equal(centres, voxel_centres(pts, 0.1))
    assert "voxelising 2,000 of 2,000 points" in stream.getvalue()
    assert "2,000 points in" in stream.getvalue()


def test_every_point_lies_in_an_occupied_voxel(points):
    res = 0.03
    centres = voxel_centres(points, res)
    assert len(np.unique(centres, axis=0)) == len(centres)
    # the nearest voxel centre of each point is within half a voxel on every axis
    d = np.abs(points[:, None, :] - centres[None, :, :]).max(axis=2).min(axis=1)
    assert np.all(d <= res / 2 + 1e-12)


def test_octomap_binary_round_trip(points):
    res = 0.05
    centres = voxel_centres(points, res)
    back = decode_binary(encode_binary(centres, res), res)
    key = lambda c: np.round(c / res).astype(int).tolist()  # noqa: E731
    assert sorted(key(back)) == sorted(key(centres))


def test_octomap_pruned_leaves_expand_and_corrupt_data_is_refused():
    res = 0.1
    block = voxel_centres(
        np.array([[x, y, z] for x in (0.05, 0.15) for y in (0.05, 0.15) for z in (0.05, 0.15)]), res
    )
    data = bytearray(encode_binary(block, res))
    assert len(decode_binary(bytes(data), res)) == 8
    with pytest.raises(Exception, match="corrupt"):
        decode_binary(bytes(data[:-2]), res)
    with pytest.raises(Exception, match="corrupt"):
        decode_binary(bytes(data) + b"\x00\x00", res)


def test_octree_is_every_voxel_whole(panda, rng):
    """The octree collides wherever a box of any of its voxels does: conservative, not points."""
    pts = rng.uniform([0.3, -0.3, 0.3], [0.6, 0.3, 0.6], size=(40, 3))
    res = 0.04
    centres = voxel_centres(pts, res)
    cloud = World((Obstacle("cloud", Octree(centres, res), np.eye(4)),))
    boxes = World(
        tuple(
            Obstacle(
                f"v{i}", Box((res, res, res)), np.block([[np.eye(3), c[:, None]], [0, 0, 0, 1]])
            )
            for i, c in enumerate(centres)
        )
    )
    checkers = [
        make_checker(panda, cloud),
        make_checker(panda, cloud, "python-fcl"),
        make_checker(panda, cloud, hierarchy=True),
    ]
    truth = make_checker(panda, boxes)
    hits = 0
    for _ in range(300):
        q = rng.uniform(panda.space.lower, panda.space.upper)
        expected = truth.is_valid(q)
        assert [c.is_valid(q) for c in checkers] == [expected] * 3, q
        hits += not expected
    assert hits > 10


def test_self_filter_removes_the_robot_and_keeps_the_clutter(panda):
    q = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
    from planner.kinematics.kinematics import Kinematics

    kin = Kinematics(panda)
    # what a camera sees of the arm: points on spheres around its link origins, plus a box
    arm = np.vstack(
        [
            kin.frame_pose(q, panda.frame_id(link))[:3, 3] + 0.02 * np.eye(3)
            for link in ("panda_link3", "panda_link5", "panda_hand")
        ]
    )
    box = Obstacle(
        "crate",
        Box((0.2, 0.2, 0.2)),
        np.block([[np.eye(3), np.array([[0.5], [0.4], [0.3]])], [0, 0, 0, 1]]),
    )
    clutter = surface_points(box, 0.01)
    res = 0.02
    centres = voxel_centres(np.vstack([arm, clutter]), res)
    world = World((Obstacle("cloud", Octree(centres, res), np.eye(4)),))
    assert not make_checker(panda, world).is_valid(q)  # the camera sees the arm
    keep = self_filter(panda, q, centres, res, padding=0.03)
    filtered = World((Obstacle("cloud", Octree(centres[keep], res), np.eye(4)),))
    assert make_checker(panda, filtered).is_valid(q)
    assert keep.sum() == len(voxel_centres(clutter, res))  # the crate is far from the arm


def _cloud_scene(tmp_path, points, **pointcloud) -> str:
    """panda_shelf with its obstacles replaced by a cloud file of `points`."""
    cloud = tmp_path / "cloud.ply"
    pc.write_ply(str(cloud), points)
    with open(SHELF) as f:
        d = yaml.safe_load(f)
    d["obstacles"] = [
        {"name": "camera", "pointcloud": {"path": "cloud.ply", "resolution": 0.02, **pointcloud}}
    ]
    path = tmp_path / "cloud_scene.yaml"
    path.write_text(yaml.safe_dump(d))
    return str(path)


def test_native_pointcloud_with_a_sensor_pose(tmp_path, rng):
    pts = rng.uniform([0.3, -0.5, 0.0], [0.9, 0.5, 0.9], size=(5000, 3))
    # the file holds the points in the sensor frame: 1 m along x, turned 90 degrees about z
    T = np.array([[0, -1, 0, 1.0], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    in_sensor = (pts - T[:3, 3]) @ T[:3, :3]
    pose = {"xyz": [1.0, 0, 0], "rpy": [0, 0, np.pi / 2]}
    scene = _cloud_scene(tmp_path, in_sensor, sensor={"pose": pose}, self_filter=False)
    spec = load_scene(scene)
    (o,) = spec.problem.world.obstacles
    assert isinstance(o.shape, Octree)
    direct = voxel_centres(pts, 0.02)
    key = lambda c: set(map(tuple, np.round(c / 0.01).astype(int)))  # noqa: E731
    assert len(key(direct) ^ key(o.shape.centres)) <= 2  # float32 rounding at a voxel face


def test_pointcloud_entry_errors(tmp_path):
    with open(SHELF) as f:
        d = yaml.safe_load(f)
    d["obstacles"] = [{"name": "cam", "pointcloud": {"path": "nowhere.ply", "resolution": 0.02}}]
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(d))
    with pytest.raises(SceneFileError, match="nowhere.ply.*not found"):
        load_scene(str(path))
    d["obstacles"] = [
        {"name": "cam", "box": [1, 1, 1], "pointcloud": {"path": "x.ply", "resolution": 0.02}}
    ]
    path.write_text(yaml.safe_dump(d))
    with pytest.raises(SceneFileError, match="pointcloud has no other shape"):
        load_scene(str(path))


@needs_mbm
@pytest.mark.parametrize("family", ["bookshelf_small_panda", "table_pick_panda"])
def test_mbm_obstacles_as_a_cloud_give_paths_clear_of_the_primitives(mbm_suite, family):
    """scripts/bench_world.py in small: obstacles sampled at 1 cm, voxelised, planned around."""
    problem = mbm_suite.problem(family, 1)
    points = np.vstack([surface_points(o, 0.01) for o in problem.world.obstacles])
    cloud = World((Obstacle("cloud", octree_from_points(points, 0.01), np.eye(4)),))
    from dataclasses import replace

    r = plan(replace(problem, world=cloud), bounded(seed=0))
    assert r.solved, r.message
    check = recheck_path(problem.robot, problem.world, r.path, step=0.005, backend="coal")
    assert check.valid, check.pairs


def test_self_filter_removes_voxels_inside_a_link(panda):
    """A voxel deep inside a link mesh touches no triangle, yet it is on the robot."""
    import pinocchio as pin

    q = panda.space.neutral()
    data, gd = panda.model.createData(), pin.GeometryData(panda.collision_model)
    pin.forwardKinematics(panda.model, data, panda.space.q_pin(q))
    pin.updateGeometryPlacements(panda.model, data, panda.collision_model, gd)
    i = next(
        i for i in range(panda.collision_model.ngeoms) if panda.geometry_link(i) == "panda_link0"
    )
    geo = panda.collision_model.geometryObjects[i].geometry.clone()
    geo.computeLocalAABB()
    inside = gd.oMg[i].act(np.asarray(geo.aabb_center, dtype=float))
    res = 0.01
    centres = voxel_centres(inside[None, :], res)
    world = World((Obstacle("cloud", Octree(centres, res), np.eye(4)),))
    assert make_checker(panda, world).is_valid(q)  # the checker sees no triangle touched
    assert not self_filter(panda, q, centres, res, padding=0.0).any()


def _cloud_and_cubes(panda, centres, res):
    """The hierarchy over an octree of `centres`, and coal over the same voxels as boxes."""
    cloud = make_checker(
        panda, World((Obstacle("cloud", Octree(centres, res), np.eye(4)),)), hierarchy=True
    )
    boxes = World(
        tuple(
            Obstacle(
                f"v{i}", Box((res, res, res)), np.block([[np.eye(3), c[:, None]], [0, 0, 0, 1]])
            )
            for i, c in enumerate(centres)
        )
    )
    return cloud, make_checker(panda, boxes)


def test_voxel_margin_bounds_hold_against_every_voxel_cube(panda, rng):
    """A margin bound on a link-cloud pair never exceeds that link's distance to the cubes."""
    from planner.collision.coal_backend import HULL_TOLERANCE

    pts = rng.uniform([0.3, -0.3, 0.3], [0.6, 0.3, 0.6], size=(40, 3))
    res = 0.04
    centres = voxel_centres(pts, res)
    cloud, truth = _cloud_and_cubes(panda, centres, res)
    grid = np.flatnonzero(cloud._grid_pairs)
    assert len(grid) and all(cloud.pairs[k].b_is_obstacle for k in grid)
    by_link = {
        int(a): np.array([k for k, p in enumerate(truth.pairs) if p.b_is_obstacle and p.a == a])
        for a in {cloud.pairs[k].a for k in grid}
    }
    proofs = 0
    for _ in range(100):
        q = rng.uniform(panda.space.lower, panda.space.upper)
        wanted = rng.uniform(1e-3, 0.1, size=len(grid))
        for exact in (False, True):
            got = cloud._distances(q, grid, wanted, exact=exact)
            assert np.all((got == wanted) | (got == -np.inf))
            for k, g, w in zip(grid, got, wanted, strict=True):
                if g == w:
                    pairs = by_link[int(cloud.pairs[k].a)]
                    d = truth.pairs_distance_bounds(q, pairs, exact=True) + HULL_TOLERANCE
                    assert d.min() >= w - 1e-9, (q, k, w, d.min())
                    proofs += 1
    assert proofs > 100


def test_wide_voxel_sets_prove_collisions_the_cubes_confirm(panda, rng):
    """A collision the spheres prove from a voxel set is one with that set's cubes."""
    res = 0.04
    xy = np.arange(-0.6, 0.6, res)  # a 1.2 m square slab at z = 0.45: wider than every link
    slab = np.stack([a.ravel() for a in np.meshgrid(xy, xy)], axis=1)
    pts = np.vstack(
        [
            np.column_stack([slab, np.full(len(slab), 0.45)]),
            rng.uniform([0.3, -0.3, 0.6], [0.5, 0.3, 0.8], size=(20, 3)),
        ]
    )
    centres = voxel_centres(pts, res)
    cloud, truth = _cloud_and_cubes(panda, centres, res)
    Q = rng.uniform(panda.space.lower, panda.space.upper, size=(400, panda.dof))
    proven = 0
    for q in Q:
        verdict = cloud.decide_states(q[None])[0]
        if verdict == -1:  # COLLIDES
            proven += 1
            assert not truth.is_valid(q), q
        assert cloud.is_valid(q) == truth.is_valid(q), q
    assert proven > 20
