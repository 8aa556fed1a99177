"""Robot geometry and obstacle shapes as meshcat objects, and the materials they wear.

Obstacle shapes go through `ShapeTable`s (one meshcat geometry, one bounding box per
shape type); the robot's Pinocchio geometries through one table keyed by coal type.
"""

from __future__ import annotations

import base64
import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from typing import Any

import coal
import numpy as np

from planner.collision.sphere_set import mesh_triangles
from planner.errors import InvalidValue
from planner.viz._meshcat import mg
from planner.world import Box, Cylinder, Mesh, Obstacle, Octree, ShapeTable, Sphere

OBSTACLE_RGBA = (0.65, 0.65, 0.7, 1.0)  # obstacles without a colour of their own


# -- materials and objects --------------------------------------------------------------


def rgb_int(rgba: Sequence[float]) -> int:
    """The colour `rgba` (components in [0, 1]) as three.js' 0xRRGGBB integer."""
    r, g, b = (int(round(255 * float(np.clip(c, 0.0, 1.0)))) for c in rgba[:3])
    return (r << 16) + (g << 8) + b


def material(rgba: Sequence[float], **kwargs: Any) -> mg.MeshPhongMaterial:
    """A Phong material of colour `rgba`; translucent ones do not write depth."""
    alpha = float(rgba[3]) if len(rgba) > 3 else 1.0
    if alpha < 1.0:
        kwargs.setdefault("depthWrite", False)  # translucent ghosts must not hide each other
    return mg.MeshPhongMaterial(
        color=rgb_int(rgba), opacity=alpha, transparent=alpha < 1.0, **kwargs
    )


def _column_major(T: np.ndarray) -> list[float]:
    return [float(v) for v in np.asarray(T, dtype=float).flatten(order="F")]


class MeshObject(mg.Mesh):
    """A meshcat mesh object with an intrinsic transform (scale, axis change) of its own."""

    def __init__(
        self, geometry: mg.Geometry, material: mg.Material, matrix: np.ndarray | None = None
    ):
        super().__init__(geometry, material)
        self.matrix = np.eye(4) if matrix is None else np.asarray(matrix, dtype=float)

    def lower(self) -> dict[str, Any]:
        """The object as meshcat sends it, with `matrix` applied before the geometry's own."""
        data = super().lower()
        data["object"]["matrix"] = _column_major(self.matrix @ self.geometry.intrinsic_transform())
        return data


class ColladaObject(mg.Mesh):
    """A Collada file drawn with its own materials, textures embedded as data URIs.

    meshcat's `DaeMeshGeometry` takes one material for the whole mesh; three.js reads
    the file's own materials from a `_meshfile_object`, which this lowers to.
    """

    def __init__(self, path: str, scale: Sequence[float] = (1.0, 1.0, 1.0)):
        mg.SceneElement.__init__(self)  # an Object for `set_object`, without geometry or material
        with open(path, encoding="utf-8") as f:
            self.text = f.read()
        self.matrix = np.diag([*map(float, scale), 1.0])
        self.resources = _collada_images(path)

    def lower(self) -> dict[str, Any]:
        """The object as meshcat sends it: the file's text, its images, the scale."""
        return {
            "metadata": {"version": 4.5, "type": "Object"},
            "geometries": [],
            "materials": [],
            "object": {
                "uuid": self.uuid,
                "type": "_meshfile_object",
                "format": "dae",
                "data": self.text,
                "resources": self.resources,
                "matrix": _column_major(self.matrix),
            },
        }


_IMAGE_TYPES = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}


def _collada_images(path: str) -> dict[str, str]:
    """The texture images a Collada file names, as data URIs keyed by the name it uses."""
    out: dict[str, str] = {}
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError:
        return out
    folder = os.path.dirname(path)
    for library in (el for el in root.iter() if el.tag.endswith("library_images")):
        for el in library.iter():
            if not el.tag.endswith("init_from") or not el.text:
                continue
            name = el.text.strip()
            file = name if os.path.isabs(name) else os.path.join(folder, name)
            mime = _IMAGE_TYPES.get(os.path.splitext(file)[1].lower())
            if mime and os.path.isfile(file):
                with open(file, "rb") as f:
                    out[name] = f"data:{mime};base64,{base64.b64encode(f.read()).decode('ascii')}"
    return out


# -- geometries -------------------------------------------------------------------------


def _mesh_file_geometry(path: str) -> mg.Geometry | None:
    """A meshcat geometry straight from an STL, OBJ or DAE file (others: None)."""
    ext = os.path.splitext(path)[1].lower()
    if ext == ".stl":
        return mg.StlMeshGeometry.from_file(path)
    if ext == ".obj":
        return mg.ObjMeshGeometry.from_file(path)
    if ext == ".dae":
        return mg.DaeMeshGeometry.from_file(path)
    return None


def _triangles(geom: Any) -> mg.TriangularMeshGeometry | None:
    """A triangle mesh geometry from a coal BVH model (None if it has no triangles)."""
    if getattr(geom, "num_tris", 0) <= 0:
        return None
    return mg.TriangularMeshGeometry(*mesh_triangles(geom))


def _rot_x_90() -> np.ndarray:
    """Rotation taking meshcat's cylinders (along y) to ours and coal's (along z)."""
    T = np.eye(4)
    T[1:3, 1:3] = [[0.0, -1.0], [1.0, 0.0]]
    return T


def _capsule(radius: float, length: float, n: int = 24) -> mg.TriangularMeshGeometry:
    """A capsule along z: a cylinder of `length` [m] with hemispherical caps."""
    rings = []
    half = n // 2
    for i in range(half + 1):  # bottom cap, pole to equator, then top cap
        a = -math.pi / 2 + (math.pi / 2) * i / half
        rings.append((radius * math.cos(a), -length / 2 + radius * math.sin(a)))
    for i in range(half + 1):
        a = (math.pi / 2) * i / half
        rings.append((radius * math.cos(a), length / 2 + radius * math.sin(a)))
    phi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    verts = np.array([[r * np.cos(p), r * np.sin(p), z] for r, z in rings for p in phi])
    return mg.TriangularMeshGeometry(verts, ring_faces(len(rings), n))


def ring_faces(rings: int, sides: int) -> np.ndarray:
    """Triangles (M, 3) joining consecutive rings of `sides` vertices each, stored ring by ring."""
    faces = []
    for i in range(rings - 1):
        for j in range(sides):
            a, b = i * sides + j, i * sides + (j + 1) % sides
            faces += [[a, b, b + sides], [a, b + sides, a + sides]]
    return np.array(faces)


# -- robot geometry ---------------------------------------------------------------------

# A coal primitive -> (meshcat geometry, intrinsic transform or None).
_COAL_PRIMITIVES: dict[type, Callable[[Any], tuple[mg.Geometry, np.ndarray | None]]] = {
    coal.Box: lambda g: (mg.Box(2.0 * np.asarray(g.halfSide)), None),
    coal.Sphere: lambda g: (mg.Sphere(float(g.radius)), None),
    coal.Ellipsoid: lambda g: (mg.Ellipsoid(np.asarray(g.radii)), None),
    coal.Cylinder: lambda g: (
        mg.Cylinder(2.0 * float(g.halfLength), float(g.radius)),
        _rot_x_90(),
    ),
    coal.Capsule: lambda g: (_capsule(float(g.radius), 2.0 * float(g.halfLength)), None),
}


def _coal_primitive(geom: Any) -> Callable[[Any], tuple[mg.Geometry, np.ndarray | None]] | None:
    """The `_COAL_PRIMITIVES` entry for `geom`'s type or a base of it (None: not a primitive)."""
    return next((_COAL_PRIMITIVES[t] for t in type(geom).__mro__ if t in _COAL_PRIMITIVES), None)


def geometry_object(g: Any, rgba: Sequence[float] | None = None) -> mg.Object | None:
    """A meshcat object for a Pinocchio `GeometryObject`; `rgba` overrides its colours.

    Coal primitives (box, sphere, ellipsoid, cylinder, capsule), mesh files (DAE with
    their own materials unless `rgba` is given, STL, OBJ), else the triangles of the
    loaded BVH. None if nothing of these applies.
    """
    geom = g.geometry
    colour = tuple(rgba) if rgba is not None else tuple(float(c) for c in g.meshColor)
    primitive = _coal_primitive(geom)
    if primitive is not None:
        geometry, matrix = primitive(geom)
        return MeshObject(geometry, material(colour), matrix)
    path = g.meshPath
    if path and os.path.isfile(path):
        scale = [float(s) for s in g.meshScale]
        if path.lower().endswith(".dae") and rgba is None and not g.overrideMaterial:
            return ColladaObject(path, scale)
        file_geometry = _mesh_file_geometry(path)
        if file_geometry is not None:
            return MeshObject(file_geometry, material(colour), np.diag([*scale, 1.0]))
    tris = _triangles(geom)
    return MeshObject(tris, material(colour)) if tris is not None else None


# -- obstacles --------------------------------------------------------------------------


def _mesh_geometry(s: Mesh) -> tuple[mg.Geometry | None, np.ndarray]:
    """A mesh file as meshcat reads it (STL, OBJ, DAE), else its triangles as coal reads them."""
    scale = np.diag([*map(float, s.scale), 1.0])
    if s.inline:
        return mg.TriangularMeshGeometry(s.vertices, s.triangles), scale
    geometry = _mesh_file_geometry(s.path)
    if geometry is None:
        geometry = _triangles(coal.MeshLoader().load(s.path))
    return geometry, scale


# Shape -> (meshcat geometry or None if it has none, intrinsic transform or None).
_OBSTACLE_GEOMETRY: ShapeTable[tuple[mg.Geometry | None, np.ndarray | None]] = ShapeTable(
    "meshcat",
    {
        Box: lambda s: (mg.Box(list(s.size)), None),
        Sphere: lambda s: (mg.Sphere(s.radius), None),
        Cylinder: lambda s: (mg.Cylinder(s.length, s.radius), _rot_x_90()),
        Mesh: _mesh_geometry,
        # the occupied voxels as points one voxel wide (a box per voxel is too heavy a page)
        Octree: lambda s: (mg.PointsGeometry(np.asarray(s.centres, dtype=np.float32).T), None),
    },
)

# Shape -> (lo, hi) corners (3,) [m] of its box in its own frame, for framing the view.
# A mesh counts as its origin only (its extent is not known without reading it).
_LOCAL_BOX: ShapeTable[tuple[np.ndarray, np.ndarray]] = ShapeTable(
    "local box",
    {
        Box: lambda s: (-np.asarray(s.size) / 2, np.asarray(s.size) / 2),
        Sphere: lambda s: (np.full(3, -s.radius), np.full(3, s.radius)),
        Cylinder: lambda s: (
            -np.array([s.radius, s.radius, s.length / 2]),
            np.array([s.radius, s.radius, s.length / 2]),
        ),
        Mesh: lambda s: (np.zeros(3), np.zeros(3)),
        Octree: lambda s: (s.lower, s.upper),
    },
)

VOXEL_RGBA = (0.45, 0.55, 0.75, 1.0)  # octree obstacles without a colour of their own


def obstacle_object(o: Obstacle) -> mg.Object:
    """A meshcat object for an obstacle, in its colour (grey if it has none; octrees blue)."""
    owner = f"obstacle '{o.name}'"
    geometry, matrix = _OBSTACLE_GEOMETRY(o.shape, owner)
    if geometry is None:
        raise InvalidValue(owner, f"cannot draw shape {o.shape!r}")
    if isinstance(geometry, mg.PointsGeometry) and isinstance(o.shape, Octree):
        colour = rgb_int(o.color or VOXEL_RGBA)
        return mg.Points(geometry, mg.PointsMaterial(size=o.shape.resolution, color=colour))
    return MeshObject(geometry, material(o.color or OBSTACLE_RGBA), matrix)


def obstacle_corners(o: Obstacle) -> np.ndarray:
    """World points (8, 3) bounding an obstacle, for framing the view."""
    lo, hi = _LOCAL_BOX(o.shape, f"obstacle '{o.name}'")
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    return corners @ o.pose[:3, :3].T + o.pose[:3, 3]


__all__ = [
    "OBSTACLE_RGBA",
    "VOXEL_RGBA",
    "ColladaObject",
    "MeshObject",
    "geometry_object",
    "material",
    "obstacle_corners",
    "obstacle_object",
    "rgb_int",
    "ring_faces",
]
