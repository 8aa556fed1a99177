"""Sphere covers computed from scratch contain their meshes; a first build says so on stderr.

Independent truth: points sampled on every triangle (corners, edge midpoints and random
points), tested against the union of the outer spheres; trimesh's signed distance for
inner spheres. The shipped covers are checked in `test_hierarchy.py`; here the cover is
computed, for meshes of the kinds a new robot brings: coarse ones with long triangles
(UR5), finely tessellated ones (Kinova), thin walls and rings (gripper parts).
"""

from __future__ import annotations

import coal
import numpy as np
import pytest
import trimesh

from planner.collision.shapes import bvh_mesh
from planner.collision.sphere_cover import spheres_of_geometry, split_triangles
from planner.collision.spheres import SphereSettings, geometry_key, mesh_triangles, robot_spheres
from planner.model.robot import Robot


def _points_on(triangles: np.ndarray, per: int, rng) -> np.ndarray:
    """`per` random points on each triangle (T, 3, 3), corners and edge midpoints included."""
    w = rng.dirichlet([1.0, 1.0, 1.0], size=(len(triangles), per))
    fixed = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, 0.5, 0], [0, 0.5, 0.5], [0.5, 0, 0.5]])
    w = np.concatenate([w, np.broadcast_to(fixed, (len(triangles), 6, 3))], axis=1)
    return np.einsum("tkv,tvc->tkc", w, triangles).reshape(-1, 3)


def _outside(points: np.ndarray, centres: np.ndarray, radii: np.ndarray) -> int:
    """How many points no sphere contains."""
    best = np.full(len(points), np.inf)
    for c, r in zip(centres, radii, strict=True):
        best = np.minimum(best, np.linalg.norm(points - c, axis=1) - r)
    return int((best > 1e-9).sum())


def _check_cover(V: np.ndarray, F: np.ndarray, rng, settings=None) -> None:
    settings = settings or SphereSettings()
    s = spheres_of_geometry(bvh_mesh(V, F), settings)
    assert 0 < len(s.outer_radii) <= settings.max_spheres
    pts = _points_on(split_triangles(V[F], 0.01), 3, rng)
    assert _outside(pts, s.outer_centres, s.outer_radii) == 0
    if len(s.inner_radii):
        mesh = trimesh.Trimesh(V, F, process=True)
        assert mesh.is_watertight
        depth = trimesh.proximity.signed_distance(mesh, s.inner_centres)  # > 0 inside
        assert np.all(depth > s.inner_radii)


@pytest.mark.parametrize(
    ("robot", "link"),
    [("ur5", "upper_arm_link_0"), ("ur5", "base_link_0"), ("kinova", "j2s6s200_link_6_0")],
)
def test_computed_covers_contain_every_point_of_robot_meshes(robot, link, rng):
    r = Robot.from_name(robot)
    (g,) = [g for g in r.collision_model.geometryObjects if g.name == link]
    V, F = mesh_triangles(g.geometry)
    _check_cover(V, F, rng)


def test_computed_covers_contain_thin_walls_and_rings(rng):
    ring = trimesh.creation.annulus(r_min=0.035, r_max=0.038, height=0.004, sections=256)
    plate = trimesh.creation.box(extents=[0.06, 0.02, 0.002])
    fin = trimesh.Trimesh(  # an open mesh: one thin folded sheet, no volume
        vertices=[[0, 0, 0], [0.05, 0, 0], [0, 0.03, 0], [0.05, 0.03, 0.001]],
        faces=[[0, 1, 2], [1, 3, 2]],
    )
    for m in (ring, plate, fin):
        _check_cover(np.asarray(m.vertices, dtype=float), np.asarray(m.faces), rng)


def test_a_tight_sphere_budget_still_covers_every_triangle(rng):
    m = trimesh.creation.icosphere(subdivisions=4, radius=0.05)  # 5120 small triangles
    settings = SphereSettings(max_spheres=8)
    _check_cover(np.asarray(m.vertices, dtype=float), np.asarray(m.faces), rng, settings)


def test_building_covers_prints_one_progress_line_per_computed_cover(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PLANNER_CACHE", str(tmp_path))
    parts = [trimesh.creation.box(extents=[0.03, 0.02, 0.01 + 0.001 * k]) for k in range(2)]
    geoms = [
        (f"part_{k}", bvh_mesh(np.asarray(p.vertices), np.asarray(p.faces)))
        for k, p in enumerate(parts)
    ]
    first = robot_spheres(geoms, robot="gizmo")
    err = capsys.readouterr().err
    assert "building sphere covers for gizmo: link 1/2 (part_0)" in err
    assert "link 2/2 (part_1)" in err
    settings = SphereSettings()
    for (_, g), s in zip(geoms, first, strict=True):
        assert (tmp_path / "spheres" / f"{geometry_key(g, settings)}.npz").is_file()
        assert isinstance(g, coal.BVHModelBase) and len(s.outer_radii)
    again = robot_spheres(geoms, robot="gizmo")  # cached: silent
    assert capsys.readouterr().err == ""
    np.testing.assert_array_equal(first[1].outer_radii, again[1].outer_radii)
