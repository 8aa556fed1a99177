"""Obstacle shapes and poses: the world's geometry, independent of any collision backend."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planner.errors import InvalidValue


@dataclass(frozen=True)
class Box:
    """A box centred on its frame; `size` holds the full side lengths x, y, z [m]."""

    size: tuple[float, float, float]


@dataclass(frozen=True)
class Sphere:
    """A sphere centred on its frame."""

    radius: float  # [m]


@dataclass(frozen=True)
class Cylinder:
    """A cylinder centred on its frame, axis along z."""

    radius: float  # [m]
    length: float  # [m], full height


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh from a file (anything assimp reads: STL, OBJ, DAE, ...)."""

    path: str
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)


Shape = Box | Sphere | Cylinder | Mesh


@dataclass(frozen=True)
class Obstacle:
    """A named obstacle: one shape at a pose T_world_shape (4, 4)."""

    name: str
    shape: Shape
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))
    color: tuple[float, float, float, float] | None = None  # RGBA in [0, 1], for viewers

    def __post_init__(self):
        pose = np.asarray(self.pose, dtype=float)
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
            raise InvalidValue(f"obstacle '{self.name}'", "pose must be a finite 4x4 transform")
        object.__setattr__(self, "pose", pose)
        _check_shape(self.name, self.shape)


def _check_shape(name: str, shape: Shape) -> None:
    dims: tuple[float, ...]
    if isinstance(shape, Box):
        dims = tuple(shape.size)
        if len(dims) != 3:
            raise InvalidValue(f"obstacle '{name}'", f"box size needs 3 values, got {len(dims)}")
    elif isinstance(shape, Sphere):
        dims = (shape.radius,)
    elif isinstance(shape, Cylinder):
        dims = (shape.radius, shape.length)
    elif isinstance(shape, Mesh):
        dims = tuple(shape.scale)
    else:
        raise InvalidValue(f"obstacle '{name}'", f"unknown shape {shape!r}")
    if not all(np.isfinite(d) and d > 0 for d in dims):
        raise InvalidValue(f"obstacle '{name}'", f"dimensions must be positive, got {dims}")


def pose_from_xyz_quat(xyz, quat_xyzw) -> np.ndarray:
    """T (4, 4) from a position and a unit quaternion (x, y, z, w), normalised here."""
    x, y, z, w = (float(v) for v in quat_xyzw)
    n = np.sqrt(x * x + y * y + z * z + w * w)
    if not np.isfinite(n) or n < 1e-9:
        raise InvalidValue("pose", f"quaternion {list(quat_xyzw)} has no direction")
    x, y, z, w = x / n, y / n, z / n, w / n
    T = np.eye(4)
    T[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    T[:3, 3] = [float(v) for v in xyz]
    return T


def pose_from_xyz_rpy(xyz, rpy) -> np.ndarray:
    """T (4, 4) from a position and roll-pitch-yaw angles [rad] (URDF convention)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    T = np.eye(4)
    T[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    T[:3, 3] = [float(v) for v in xyz]
    return T


def quat_xyzw_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of a rotation matrix, w >= 0."""
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s, (R[1, 0] - R[0, 1]) / s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def min_feature_size(obstacles: list[Obstacle]) -> float:
    """The thinnest obstacle dimension [m] (inf for an empty world; meshes count as 1 cm)."""
    sizes = [np.inf]
    for o in obstacles:
        s = o.shape
        if isinstance(s, Box):
            sizes.append(min(s.size))
        elif isinstance(s, Sphere):
            sizes.append(2 * s.radius)
        elif isinstance(s, Cylinder):
            sizes.append(min(2 * s.radius, s.length))
        else:
            sizes.append(0.01)
    return float(min(sizes))


@dataclass(frozen=True)
class World:
    """Obstacles plus the pairs of bodies allowed to touch (links or obstacles, by name)."""

    obstacles: tuple[Obstacle, ...] = ()
    allowed: frozenset[frozenset[str]] = frozenset()

    def __post_init__(self):
        names = [o.name for o in self.obstacles]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise InvalidValue(
                "world", f"obstacle names must be unique, repeated: {', '.join(dup)}"
            )
        object.__setattr__(self, "obstacles", tuple(self.obstacles))

    def is_allowed(self, a: str, b: str) -> bool:
        """True if bodies `a` and `b` may touch."""
        return frozenset((a, b)) in self.allowed

    def obstacle(self, name: str) -> Obstacle:
        """The obstacle of that name."""
        for o in self.obstacles:
            if o.name == name:
                return o
        from planner.errors import UnknownName

        raise UnknownName(name, [o.name for o in self.obstacles])
