"""The world: named obstacles at poses, and the pairs of bodies allowed to touch."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from planner.errors import InvalidValue, UnknownName
from planner.world.shapes import Shape, check_shape, feature_size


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
        check_shape(self.shape, f"obstacle '{self.name}'")


def min_feature_size(obstacles: list[Obstacle]) -> float:
    """The thinnest obstacle dimension [m] (inf for an empty world; meshes count as 1 cm)."""
    return float(min((feature_size(o.shape, o.name) for o in obstacles), default=np.inf))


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
        raise UnknownName(name, [o.name for o in self.obstacles])

    def with_obstacle(self, obstacle: Obstacle) -> World:
        """A copy with `obstacle` added, or in place of the obstacle of its name."""
        kept = [o for o in self.obstacles if o.name != obstacle.name]
        if len(kept) == len(self.obstacles):
            return replace(self, obstacles=(*self.obstacles, obstacle))
        return replace(
            self,
            obstacles=tuple(obstacle if o.name == obstacle.name else o for o in self.obstacles),
        )

    def with_pose(self, name: str, pose: np.ndarray) -> World:
        """A copy with obstacle `name` moved to `pose` (4, 4), T_world_shape."""
        return self.with_obstacle(replace(self.obstacle(name), pose=pose))

    def without(self, name: str) -> World:
        """A copy without obstacle `name` (and without the allowed pairs that name it)."""
        self.obstacle(name)  # raise on an unknown name
        return World(
            tuple(o for o in self.obstacles if o.name != name),
            frozenset(p for p in self.allowed if name not in p),
        )


__all__ = ["Obstacle", "World", "min_feature_size"]
