"""Bundle a scene whose clutter exists only as a simulated depth camera's point cloud.

Reads a native scene, casts one ray per pixel of a pinhole depth camera at its obstacles
and at the robot in its start state (first hit only, so surfaces the camera cannot see are
missing, as in real data: undersides, backs, what the arm hides), and writes

- the points, in the camera frame, as a binary PLY (`<out folder>/data/<out name>.ply`);
- a scene YAML with the source's robot, attached bodies, start, goal, planner and
  collision settings, whose one obstacle is that cloud
  (`pointcloud: {path, resolution, sensor: {pose: T_world_camera}, self_filter}`).

The camera sees the arm as a real one does; the scene's self filter must remove it.

Camera frame: ROS's optical frame, z forward (the optical axis), x right and y down in the
image. Pixel (u, v), u in [0, W), v in [0, H), looks along
((u + 1/2 - W/2) / f, (v + 1/2 - H/2) / f, 1) with f = (W/2) / tan(fov/2): the field of
view is horizontal, pixels are square. The camera's x axis is horizontal (normal to the
world's z and the optical axis), so the image is upright.

`--goal` replaces the source's goal: the bundled scene needs one (its header says why).
The script checks what it wrote: it exits 1 if the start or the goal is in collision with
the cloud or a voxel of the arm survives the self filter, and reports whether the start
collides without the self filter (it should: the camera sees the arm).

    python scripts/make_pointcloud_scene.py --goal -0.251 0.18 -0.296 -1.559 -1.174 3.63 -1.245
    python scripts/make_pointcloud_scene.py --noise-std 0.003 --out scenes/panda_shelf_noisy.yaml

The first writes the bundled scenes/panda_shelf_pointcloud.yaml (the exact command, every
option spelled out, heads the file).
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import textwrap
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

import coal
import numpy as np
import pinocchio as pin
import trimesh

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, ROOT)

from planner.collision import make_checker  # noqa: E402
from planner.collision.self_filter import DEFAULT_PADDING  # noqa: E402
from planner.collision.shapes import coal_shape  # noqa: E402
from planner.io.pointcloud import read_points, write_ply  # noqa: E402
from planner.io.poses import read_pose  # noqa: E402
from planner.io.scene import SceneSpec, load_scene  # noqa: E402
from planner.io.world_spec import read_obstacle  # noqa: E402
from planner.io.yamlio import dump_yaml, load_yaml  # noqa: E402
from planner.model.robot import Robot  # noqa: E402
from planner.model.spatial import quat_xyzw_from_matrix  # noqa: E402
from planner.planning.problem import JointGoal  # noqa: E402
from planner.world.octomap import voxel_centres  # noqa: E402
from planner.world.shapes import Box, Cylinder, Mesh, Octree, ShapeTable, Sphere  # noqa: E402
from planner.world.world import Obstacle, World  # noqa: E402

SOURCE = os.path.join(ROOT, "scenes", "panda_shelf.yaml")  # the README's default scene
OUT = os.path.join(ROOT, "scenes", "panda_shelf_pointcloud.yaml")
CLOUD_NAME = "camera_cloud"  # the scene's one obstacle
EPS = 1e-9  # [m] hits nearer than this along a ray are ignored
LEAF_TRIANGLES = 64  # triangles per leaf of a mesh's box tree
CHUNK = 1 << 20  # ray-triangle pairs tested at once (memory bound)

# Why exact numpy intersections and not trimesh's ray intersector: without embree (not a
# dependency) trimesh falls back to `ray_triangle`, which gathers candidate triangles per
# ray from an r-tree of the ray's bounding box; at 320x240 against the Panda's visual
# meshes (135k triangles) it ran this 2-core machine out of memory. The primitives are
# intersected in closed form (exact: a tessellated cylinder is not), and meshes by
# Moller-Trumbore over a median-split box tree, all vectorised over the rays.

HitFn = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""(origins (N, 3), unit directions (N, 3), t_max (N,)) in the body frame -> t (N,) [m].

The first hit along each ray, inf on a miss (a hit beyond `t_max` may be reported as inf).
"""


# -- ray-shape intersections, in the shape's frame --------------------------------------


def _first_positive(*ts: np.ndarray) -> np.ndarray:
    """Element-wise the smallest candidate t > EPS, inf where there is none."""
    t = np.stack(ts)
    return np.where(np.isfinite(t) & (t > EPS), t, np.inf).min(axis=0)


def _slab(
    o: np.ndarray, inv_d: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Entry and exit t (N,) of rays through the axis-aligned box [lo, hi] (entry > exit: miss)."""
    t1, t2 = (lo - o) * inv_d, (hi - o) * inv_d
    return np.minimum(t1, t2).max(axis=1), np.maximum(t1, t2).min(axis=1)


def _inverse(d: np.ndarray) -> np.ndarray:
    """1 / d with zero components taken as +1e-300, so slabs stay finite or +-inf, never NaN."""
    with np.errstate(divide="ignore", over="ignore"):
        return 1.0 / np.where(d == 0.0, 1e-300, d)


def hit_box(o: np.ndarray, d: np.ndarray, t_max: np.ndarray, *, half: np.ndarray) -> np.ndarray:
    """First hit on a box centred on its frame, of half sides `half` (3,) [m]."""
    near, far = _slab(o, _inverse(d), -half, half)
    return np.where(near <= far, _first_positive(near, far), np.inf)


def hit_sphere(o: np.ndarray, d: np.ndarray, t_max: np.ndarray, *, radius: float) -> np.ndarray:
    """First hit on a sphere centred on its frame."""
    b = np.einsum("ij,ij->i", o, d)
    disc = b * b - (np.einsum("ij,ij->i", o, o) - radius * radius)
    root = np.sqrt(np.where(disc >= 0, disc, np.nan))
    return _first_positive(-b - root, -b + root)


def hit_cylinder(
    o: np.ndarray, d: np.ndarray, t_max: np.ndarray, *, radius: float, half_length: float
) -> np.ndarray:
    """First hit on a closed cylinder centred on its frame, axis along z."""
    a = d[:, 0] ** 2 + d[:, 1] ** 2
    b = o[:, 0] * d[:, 0] + o[:, 1] * d[:, 1]
    c = o[:, 0] ** 2 + o[:, 1] ** 2 - radius * radius
    disc = b * b - a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(np.where((disc >= 0) & (a > 0), disc, np.nan))
        sides = [(-b - root) / a, (-b + root) / a]
        caps = [(z - o[:, 2]) / d[:, 2] for z in (-half_length, half_length)]
    ts = []
    for t in sides:
        ts.append(np.where(np.abs(o[:, 2] + t * d[:, 2]) <= half_length, t, np.inf))
    for t in caps:
        x, y = o[:, 0] + t * d[:, 0], o[:, 1] + t * d[:, 1]
        ts.append(np.where(x * x + y * y <= radius * radius, t, np.inf))
    return _first_positive(*ts)


def hit_capsule(
    o: np.ndarray, d: np.ndarray, t_max: np.ndarray, *, radius: float, half_length: float
) -> np.ndarray:
    """First hit on a capsule centred on its frame, axis along z (segment of half length)."""
    side = hit_cylinder(o, d, t_max, radius=radius, half_length=half_length)
    ends = [
        hit_sphere(o - [0.0, 0.0, z], d, t_max, radius=radius) for z in (-half_length, half_length)
    ]
    return np.minimum(side, np.minimum(*ends))


@dataclass(frozen=True)
class _Node:
    """A node of a mesh's box tree: its bounds, and children or (at a leaf) triangles."""

    lo: np.ndarray  # (3,) [m]
    hi: np.ndarray  # (3,) [m]
    children: tuple[_Node, ...] = ()
    leaf: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # (k, 3) v0, v1 - v0, v2 - v0


def box_tree(triangles: np.ndarray) -> _Node:
    """A median-split bounding-box tree over `triangles` (M, 3, 3) [m]."""
    flat = triangles.reshape(-1, 3)
    lo, hi = flat.min(axis=0), flat.max(axis=0)
    if len(triangles) <= LEAF_TRIANGLES:
        v0 = triangles[:, 0]
        return _Node(lo, hi, leaf=(v0, triangles[:, 1] - v0, triangles[:, 2] - v0))
    centroids = triangles.mean(axis=1)
    axis = int(np.argmax(centroids.max(axis=0) - centroids.min(axis=0)))
    order = np.argsort(centroids[:, axis], kind="stable")
    half = len(order) // 2
    return _Node(lo, hi, (box_tree(triangles[order[:half]]), box_tree(triangles[order[half:]])))


def _hit_leaf(
    leaf: tuple[np.ndarray, np.ndarray, np.ndarray], o: np.ndarray, d: np.ndarray
) -> np.ndarray:
    """Moller-Trumbore: first hit t (n,) of rays (n, 3) on a leaf's triangles (v0, e1, e2)."""
    v0, e1, e2 = leaf
    out = np.full(len(o), np.inf)
    step = max(1, CHUNK // len(v0))
    for s in range(0, len(o), step):
        oo, dd = o[s : s + step, None, :], d[s : s + step, None, :]
        p = np.cross(dd, e2)
        det = np.einsum("ijk,jk->ij", p, e1)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            sv = oo - v0
            u = np.einsum("ijk,ijk->ij", sv, p) * inv
            q = np.cross(sv, e1)
            v = np.einsum("ijk,ijk->ij", np.broadcast_to(dd, q.shape), q) * inv
            t = np.einsum("ijk,jk->ij", q, e2) * inv
            ok = (np.abs(det) > 1e-15) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > EPS)
        out[s : s + step] = np.where(ok, t, np.inf).min(axis=1)
    return out


def hit_mesh(o: np.ndarray, d: np.ndarray, t_max: np.ndarray, *, tree: _Node) -> np.ndarray:
    """First hit on a triangle mesh, walking its box tree with the rays that enter each box."""
    out = np.full(len(o), np.inf)
    inv_d = _inverse(d)
    stack = [(tree, np.arange(len(o)))]
    while stack:
        node, idx = stack.pop()
        near, far = _slab(o[idx], inv_d[idx], node.lo, node.hi)
        best = np.minimum(out[idx], t_max[idx])
        idx = idx[(near <= far) & (far > EPS) & (near < best)]
        if not len(idx):
            continue
        if node.leaf is None:
            stack.extend((child, idx) for child in node.children)
        else:
            out[idx] = np.minimum(out[idx], _hit_leaf(node.leaf, o[idx], d[idx]))
    return out


# -- what the camera sees -----------------------------------------------------------------


@dataclass(frozen=True)
class Surface:
    """One body the camera can see: a hit function in its own frame, at a world pose."""

    name: str
    on_robot: bool
    T_world_body: np.ndarray  # (4, 4)
    hit: HitFn


def _mesh_file_triangles(s: Mesh) -> np.ndarray:
    mesh = trimesh.load(s.path, force="mesh")
    return np.asarray(mesh.vertices)[np.asarray(mesh.faces)] * np.asarray(s.scale)


def _no_octree(s: Octree) -> HitFn:
    raise ValueError("the source scene already holds an octree; give a scene of shapes")


# Obstacle shape -> its hit function.
OBSTACLE_HITS: ShapeTable[HitFn] = ShapeTable(
    "ray hits",
    {
        Box: lambda s: partial(hit_box, half=0.5 * np.asarray(s.size, dtype=float)),
        Sphere: lambda s: partial(hit_sphere, radius=s.radius),
        Cylinder: lambda s: partial(hit_cylinder, radius=s.radius, half_length=0.5 * s.length),
        Mesh: lambda s: partial(hit_mesh, tree=box_tree(_mesh_file_triangles(s))),
        Octree: _no_octree,
    },
)


def _bvh_triangles(g: coal.BVHModelBase) -> np.ndarray:
    """Triangles (M, 3, 3) [m] of a coal mesh (vertices already scaled by Pinocchio)."""
    v = np.asarray(g.vertices(), dtype=float)
    f = np.array([[t[0], t[1], t[2]] for t in map(g.tri_indices, range(g.num_tris))])
    return v[f]


# Robot geometry (coal) -> its hit function; isinstance order matters for none of these.
ROBOT_HITS: dict[type, Callable[[Any], HitFn]] = {
    coal.BVHModelBase: lambda g: partial(hit_mesh, tree=box_tree(_bvh_triangles(g))),
    coal.Box: lambda g: partial(hit_box, half=np.asarray(g.halfSide, dtype=float)),
    coal.Sphere: lambda g: partial(hit_sphere, radius=float(g.radius)),
    coal.Cylinder: lambda g: partial(
        hit_cylinder, radius=float(g.radius), half_length=float(g.halfLength)
    ),
    coal.Capsule: lambda g: partial(
        hit_capsule, radius=float(g.radius), half_length=float(g.halfLength)
    ),
}


def _robot_hit(g: pin.GeometryObject) -> HitFn:
    for kind, make in ROBOT_HITS.items():
        if isinstance(g.geometry, kind):
            return make(g.geometry)
    known = ", ".join(k.__name__ for k in ROBOT_HITS)
    raise ValueError(f"robot geometry '{g.name}' is a {type(g.geometry).__name__}; known: {known}")


def obstacle_surfaces(obstacles: tuple[Obstacle, ...]) -> list[Surface]:
    """The obstacles as the camera sees them."""
    return [Surface(o.name, False, o.pose, OBSTACLE_HITS(o.shape, o.name)) for o in obstacles]


def robot_surfaces(robot: Robot, q: np.ndarray, geometry: str) -> list[Surface]:
    """The robot at configuration `q` (dof,): its `visual` or `collision` geometry.

    Attached bodies (collision geometry only) are seen in both cases.
    """
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, robot.space.q_pin(q))
    models = [(robot.collision_model, robot.attached_geometry)]
    if geometry == "visual":
        models.insert(0, (robot.visual_model, None))
    out = []
    for gm, only in models:
        gd = pin.GeometryData(gm)
        pin.updateGeometryPlacements(robot.model, data, gm, gd)
        for i, g in enumerate(gm.geometryObjects):
            if geometry == "collision" or only is None or i in only:
                out.append(Surface(g.name, True, gd.oMg[i].homogeneous, _robot_hit(g)))
    return out


def cast(
    eye: np.ndarray, dirs: np.ndarray, surfaces: list[Surface], max_range: float
) -> tuple[np.ndarray, np.ndarray]:
    """First hits of rays from `eye` (3,) along unit `dirs` (N, 3), world frame.

    Returns t (N,) [m] (inf: no hit within `max_range`) and the index of the surface hit
    (N,) (-1: none).
    """
    t = np.full(len(dirs), float(max_range))
    which = np.full(len(dirs), -1)
    for k, s in enumerate(surfaces):
        R, p = s.T_world_body[:3, :3], s.T_world_body[:3, 3]
        o_local = np.broadcast_to((eye - p) @ R, dirs.shape)  # R^T (eye - p)
        t_k = s.hit(o_local, dirs @ R, t)
        closer = t_k < t
        t[closer], which[closer] = t_k[closer], k
    t[which < 0] = np.inf
    return t, which


# -- the camera ---------------------------------------------------------------------------


def look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """T_world_camera (4, 4) of an optical frame at `eye` looking at `target`, image upright."""
    z = target - eye
    if np.linalg.norm(z) < 1e-9:
        raise ValueError("--eye and --target coincide")
    z = z / np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    if np.linalg.norm(x) < 1e-6:
        raise ValueError("the camera looks straight up or down: its image has no 'up'")
    x = x / np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = eye
    return T


def pixel_rays(width: int, height: int, fov_deg: float) -> np.ndarray:
    """Unit ray directions (H*W, 3) in the camera frame, row by row (see the module doc)."""
    f = 0.5 * width / np.tan(0.5 * np.radians(fov_deg))
    u, v = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    d = np.stack([(u - 0.5 * width) / f, (v - 0.5 * height) / f, np.ones_like(u)], -1)
    d = d.reshape(-1, 3)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def pose_entry(T: np.ndarray) -> dict[str, list[float]]:
    """`{xyz, quat: [x, y, z, w]}` of T (4, 4), rounded to 1e-9."""
    return {
        "xyz": [round(float(x), 9) for x in T[:3, 3]],
        "quat": [round(float(x), 9) for x in quat_xyzw_from_matrix(T[:3, :3])],
    }


# -- the scene file -----------------------------------------------------------------------


def clearance(
    robot: Robot, q: np.ndarray, obstacles: tuple[Obstacle, ...]
) -> tuple[float, str, str]:
    """Least distance [m] from the robot's moving collision geometry at `q` to `obstacles`.

    Returns it with the (link, obstacle) pair. Geometry on the base (Pinocchio joint 0) is
    skipped: it never moves, and the self filter clears the cloud around it.
    """
    data, gm = robot.model.createData(), robot.collision_model
    gd = pin.GeometryData(gm)
    pin.forwardKinematics(robot.model, data, robot.space.q_pin(q))
    pin.updateGeometryPlacements(robot.model, data, gm, gd)
    shapes = [
        (coal_shape(o.shape, o.name), coal.Transform3s(o.pose[:3, :3], o.pose[:3, 3]), o.name)
        for o in obstacles
    ]
    best = (np.inf, "", "")
    for i, g in enumerate(gm.geometryObjects):
        if g.parentJoint == 0:
            continue
        T = coal.Transform3s(gd.oMg[i].rotation, gd.oMg[i].translation)
        for shape, T_obstacle, name in shapes:
            r = coal.DistanceResult()
            coal.distance(g.geometry, T, shape, T_obstacle, coal.DistanceRequest(), r)
            best = min(best, (float(r.min_distance), robot.geometry_link(i), name))
    return best


def scene_document(
    source: dict[str, Any], name: str, obstacle: dict[str, Any], dropped: set[str]
) -> dict[str, Any]:
    """The source scene's mapping with its obstacles replaced by `obstacle`, name first.

    Allowed-collision pairs that name a dropped obstacle go with it.
    """
    if source.get("moveit_scene") is not None:
        raise ValueError("the source scene has a moveit_scene: its obstacles would stay")
    text = str(source.get("description") or source.get("name") or "").strip()
    out: dict[str, Any] = {
        "name": name,
        "description": f"{text} Its clutter exists only as the point cloud of one simulated "
        "depth camera (hidden surfaces missing; the arm filtered out at the start).".strip(),
    }
    for k, v in source.items():
        if k == "obstacles":
            out[k] = [obstacle]
        elif k == "allowed_collisions":
            kept = [p for p in v or [] if not dropped & set(p)]
            if kept:
                out[k] = kept
        elif k not in out:
            out[k] = v
    out.setdefault("obstacles", [obstacle])
    return out


def _rel(path: str) -> str:
    """`path` relative to the clone."""
    return os.path.relpath(os.path.abspath(path), ROOT)


def _command(args: argparse.Namespace) -> str:
    """The exact command that regenerates the output, every option spelled out."""

    def nums(v: list[float]) -> str:
        return " ".join(f"{x:.10g}" for x in v)

    parts = [
        "python scripts/make_pointcloud_scene.py",
        f"--source {shlex.quote(_rel(args.source))}",
        f"--out {shlex.quote(_rel(args.out))}",
        f"--eye {nums(args.eye)}",
        f"--target {nums(args.target)}",
        f"--width {args.width} --height {args.height} --fov-deg {args.fov_deg:g}",
        f"--max-range {args.max_range:g}",
        f"--noise-std {args.noise_std:g} --seed {args.seed}",
        f"--resolution {args.resolution:g} --self-filter {args.self_filter:g}",
        f"--robot-geometry {args.robot_geometry}",
    ]
    if args.goal is not None:
        parts.append(f"--goal {nums(args.goal)}")
    return " ".join(parts)


def _header(args: argparse.Namespace, spec: SceneSpec, goal: np.ndarray | None) -> str:
    """The YAML's comment: the command, what the scene is, and why the goal moved if it did."""
    kept = "robot, start and planner" if goal is not None else "robot, start, goal and planner"
    text = (
        f"The {kept} of {_rel(args.source)}; its obstacles exist only as one simulated depth "
        f"camera sees them ({args.width}x{args.height} px, {args.fov_deg:g} deg field of view): "
        "one ray per pixel, first hit only, so hidden surfaces are missing. sensor.pose is "
        "T_world_camera, an optical frame (z forward, x right, y down); the points are in it. "
        f"The rays also hit the arm at the start ({args.robot_geometry} meshes): the self "
        "filter removes it (with `self_filter: false` the start is in collision with the cloud)."
    )
    if goal is not None and not isinstance(spec.problem.goal, JointGoal):
        text += " The goal is --goal, not the source's pose goal."
    elif goal is not None:
        q0 = spec.problem.goal.q
        d0 = clearance(spec.robot, q0, spec.world.obstacles)
        d1 = clearance(spec.robot, goal, spec.world.obstacles)
        reach = np.sqrt(3.0) * args.resolution
        text += (
            f" The goal is not the source's {np.round(q0, 3).tolist()}: that one clears "
            f"{d0[2]} by {d0[0] * 1e3:.1f} mm ({d0[1]}), and a voxel holding a surface point may "
            f"reach {reach * 1e3:.1f} mm beyond the surface. This one is at most "
            f"{np.abs(goal - q0).max():.3f} rad per joint from it and clears the obstacles by "
            f"{d1[0] * 1e3:.1f} mm ({d1[1]} - {d1[2]})."
        )
    lines = [
        "# Generated by scripts/make_pointcloud_scene.py; regenerate, in the clone, with",
        f"#   {_command(args)}",
        textwrap.fill(text, 92, initial_indent="# ", subsequent_indent="# "),
    ]
    return "\n".join(lines) + "\n"


# -- the command --------------------------------------------------------------------------


def _arguments() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", default=SOURCE, help="scene of shapes (default: %(default)s)")
    ap.add_argument("--out", default=OUT, help="scene YAML to write; the PLY goes to data/ by it")
    # Behind and above the robot's base, as a head or tripod camera: it sees the shelf's front
    # and both compartments, and the arm at the start hides little of them. (From the
    # robot's right, (-0.45, -0.75, 0.95), the arm hides the left panel's front edge and
    # planned paths cut through it.)
    ap.add_argument("--eye", type=float, nargs=3, default=[-0.6, 0.1, 1.2], help="[m] world")
    ap.add_argument("--target", type=float, nargs=3, default=[0.7, 0.0, 0.42], help="[m] world")
    ap.add_argument("--width", type=int, default=320, help="[px]")
    ap.add_argument("--height", type=int, default=240, help="[px]")
    ap.add_argument("--fov-deg", type=float, default=60.0, help="[deg] horizontal field of view")
    ap.add_argument("--max-range", type=float, default=4.0, help="[m] farther hits are dropped")
    ap.add_argument("--noise-std", type=float, default=0.0, help="[m] range noise along each ray")
    ap.add_argument("--seed", type=int, default=0, help="seed of the noise")
    ap.add_argument("--resolution", type=float, default=0.02, help="[m] voxel side in the scene")
    ap.add_argument(
        "--self-filter", type=float, default=DEFAULT_PADDING, help="[m] the scene's self filter"
    )
    ap.add_argument(
        "--robot-geometry",
        choices=("visual", "collision"),
        default="visual",  # what a camera sees; the self filter works on the collision geometry
        help="robot meshes the rays hit",
    )
    ap.add_argument(
        "--goal", type=float, nargs="+", default=None, help="[rad] goal (default: the source's)"
    )
    args = ap.parse_args()
    for k in ("width", "height", "fov_deg", "max_range", "resolution"):
        if not getattr(args, k) > 0:
            ap.error(f"--{k.replace('_', '-')} must be > 0")
    if args.fov_deg >= 180 or args.noise_std < 0 or args.self_filter < 0:
        ap.error("--fov-deg must be < 180, --noise-std and --self-filter >= 0")
    if os.path.dirname(os.path.abspath(args.out)) != os.path.dirname(os.path.abspath(args.source)):
        ap.error("--out must be beside --source: the copied entries keep their relative paths")
    return args


def main() -> int:
    args = _arguments()
    spec = load_scene(args.source)
    source = load_yaml(args.source)
    goal = None if args.goal is None else spec.robot.space.check_configuration(args.goal, "--goal")
    out_dir = os.path.dirname(os.path.abspath(args.out))
    name = os.path.splitext(os.path.basename(args.out))[0]
    ply = os.path.join(out_dir, "data", f"{name}.ply")

    # The pose as written, read back: the points and the file agree to the last digit.
    pose = pose_entry(look_at(np.asarray(args.eye), np.asarray(args.target)))
    T_world_camera = read_pose(pose, "sensor.pose")
    dirs_camera = pixel_rays(args.width, args.height, args.fov_deg)
    surfaces = obstacle_surfaces(spec.world.obstacles) + robot_surfaces(
        spec.robot, spec.problem.start, args.robot_geometry
    )
    dirs_world = dirs_camera @ T_world_camera[:3, :3].T
    t, which = cast(T_world_camera[:3, 3], dirs_world, surfaces, args.max_range)
    hit = which >= 0
    rng = np.random.default_rng(args.seed)
    t_hit = t[hit] + (rng.normal(0.0, args.noise_std, hit.sum()) if args.noise_std else 0.0)
    keep = (t_hit > EPS) & (t_hit <= args.max_range)
    points_camera = t_hit[keep, None] * dirs_camera[hit][keep]
    labels = which[hit][keep]
    if not len(points_camera):
        raise SystemExit("no ray hits anything: point the camera at the scene (--eye, --target)")
    os.makedirs(os.path.dirname(ply), exist_ok=True)
    write_ply(ply, points_camera)

    obstacle = {
        "name": CLOUD_NAME,
        "pointcloud": {
            "path": os.path.relpath(ply, out_dir),
            "resolution": args.resolution,
            "sensor": {"pose": pose},
            "self_filter": args.self_filter,
        },
        "color": [0.3, 0.6, 0.9, 1.0],
    }
    doc = scene_document(source, name, obstacle, {o.name for o in spec.world.obstacles})
    if goal is not None:
        doc["goal"] = [round(float(x), 6) for x in goal]
    with open(args.out, "w") as f:
        f.write(_header(args, spec, goal))
        dump_yaml(doc, f, sort_keys=False, default_flow_style=None, width=100)
    return _summary(args, spec, surfaces, labels, ply, T_world_camera, obstacle, out_dir)


def _summary(
    args: argparse.Namespace,
    spec: SceneSpec,
    surfaces: list[Surface],
    labels: np.ndarray,
    ply: str,
    T_world_camera: np.ndarray,
    obstacle: dict[str, Any],
    out_dir: str,
) -> int:
    """Print rays, hits per body, the files, the voxels, and the written scene's checks.

    Returns 0, or 1 if voxels of the arm survive the self filter or the written scene's
    start or goal is in collision.
    """
    rays = args.width * args.height
    on_robot = np.array([surfaces[k].on_robot for k in labels])
    print(f"rays {rays:,}, hits {len(labels):,} ({len(labels) / rays:.0%})")
    print(f"  on the robot: {int(on_robot.sum()):,}; on obstacles: {int((~on_robot).sum()):,}")
    counts = np.bincount(labels, minlength=len(surfaces))
    for k in np.flatnonzero(counts):
        if not surfaces[k].on_robot:
            print(f"    {surfaces[k].name}: {counts[k]:,}")
    points = read_points(ply)  # as the scene reads them (float32)
    print(f"wrote {_rel(ply)} ({len(points):,} points, {os.path.getsize(ply) / 1e3:.0f} kB)")
    print(f"wrote {_rel(args.out)}")

    res = args.resolution
    world = points @ T_world_camera[:3, :3].T + T_world_camera[:3, 3]
    all_voxels = _keys(voxel_centres(world, res), res)
    robot_voxels = _keys(voxel_centres(world[on_robot], res), res) if on_robot.any() else set()
    scene = load_scene(args.out)
    kept = _keys(scene.world.obstacle(CLOUD_NAME).shape.centres, res)
    print(
        f"voxels of {res:g} m: {len(all_voxels):,}, {len(robot_voxels):,} of them hold robot "
        f"points; the self filter ({args.self_filter:g} m) keeps {len(kept):,}, drops "
        f"{len(all_voxels) - len(kept):,}"
    )
    print(
        f"  robot voxels left after the filter: {len(robot_voxels & kept):,}; obstacle-only "
        f"voxels dropped near the arm: {len((all_voxels - robot_voxels) - kept):,}"
    )
    checker = make_checker(scene.robot, scene.world)
    bad = len(robot_voxels & kept)
    if bad:  # e.g. voxels deep inside a link mesh, which coal's mesh tests do not see
        print(f"  warning: {bad} voxels of the arm survive the self filter")
    states = [("start", scene.problem.start)]
    if isinstance(scene.problem.goal, JointGoal):
        states.append(("goal", scene.problem.goal.q))
    for what, q in states:
        pairs = checker.colliding_pairs(q)
        d, link, near = clearance(spec.robot, q, spec.world.obstacles)
        state = f"in collision with {_links(pairs)}" if pairs else "free"
        print(f"{what}: {state}; clears the source's {near} by {d * 1e3:.1f} mm ({link})")
        bad += bool(pairs)
    unfiltered = read_obstacle(obstacle, 0, out_dir)  # no robot: no self filter
    raw = make_checker(scene.robot, World((unfiltered,)))
    pairs = raw.colliding_pairs(scene.problem.start)
    state = f"in collision with {_links(pairs)}" if pairs else "free"
    print(f"without the self filter the start is {state}")
    if bad:
        print("the scene is not as it should be: see --goal, --eye, --resolution")
    return 1 if bad else 0


def _links(pairs: list[tuple[str, str]]) -> str:
    """The robot links of colliding (link, body) pairs, each once."""
    return ", ".join(dict.fromkeys(a for a, _ in pairs))


def _keys(centres: np.ndarray, resolution: float) -> set[tuple[int, int, int]]:
    """Voxel centres as integer grid keys, for set arithmetic."""
    return set(map(tuple, np.floor(np.asarray(centres) / resolution).astype(np.int64).tolist()))


if __name__ == "__main__":
    raise SystemExit(main())
