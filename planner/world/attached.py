"""Bodies the robot carries (grasped objects, tools) and the padding of its collision geometry.

Both describe what a user asked for; `planner.collision.attached` turns them into the
collision geometry of a derived robot, where every checker, certificate and sphere cover
sees them as robot geometry.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.errors import InvalidValue
from planner.world.shapes import Octree, Shape, check_shape


@dataclass(frozen=True)
class AttachedBody:
    """A shape fixed to robot link `link` at `pose` (T_link_body (4, 4)).

    It moves with the link and is checked against every obstacle and every robot link
    except its own link and `touch_links` (typically the fingers that hold it).
    """

    name: str
    link: str
    shape: Shape
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))
    touch_links: tuple[str, ...] = ()
    color: tuple[float, float, float, float] | None = None  # RGBA in [0, 1], for viewers

    def __post_init__(self):
        where = f"attached body '{self.name}'"
        pose = np.asarray(self.pose, dtype=float)
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
            raise InvalidValue(where, "pose must be a finite 4x4 transform")
        if isinstance(self.shape, Octree):
            raise InvalidValue(where, "an octree cannot be attached")
        check_shape(self.shape, where)
        object.__setattr__(self, "pose", pose)
        object.__setattr__(self, "touch_links", tuple(self.touch_links))


def _non_negative(values: Mapping[str, float], what: str, *, positive: bool = False) -> None:
    for name, v in values.items():
        ok = np.isfinite(v) and (v > 0 if positive else v >= 0)
        if not ok:
            need = "positive" if positive else "non-negative"
            raise InvalidValue(f"{what} of '{name}'", f"must be finite and {need}, got {v!r}")


@dataclass(frozen=True)
class CollisionPadding:
    """How much the robot's collision geometry grows: MoveIt's `link_padding` and `link_scale`.

    `padding` [m] applies to every link and attached body not named in `links`; `links`
    maps a link or an attached body to its own padding [m]; `scale` maps a link to a
    factor by which its geometry grows about each geometry's own frame. An attached body
    without an entry takes its link's padding and scale (as MoveIt does).
    """

    padding: float = 0.0  # [m]
    links: Mapping[str, float] = field(default_factory=dict)  # [m]
    scale: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self):
        _non_negative({"every link": self.padding}, "padding")
        _non_negative(self.links, "padding")
        _non_negative(self.scale, "scale", positive=True)
        object.__setattr__(self, "padding", float(self.padding))
        object.__setattr__(self, "links", {k: float(v) for k, v in self.links.items()})
        object.__setattr__(self, "scale", {k: float(v) for k, v in self.scale.items()})

    @property
    def is_zero(self) -> bool:
        """True if nothing grows."""
        return (
            self.padding == 0
            and not any(self.links.values())
            and all(v == 1 for v in self.scale.values())
        )

    def padding_of(self, body: str, link: str | None = None) -> float:
        """Padding [m] of link or attached body `body` (carried by `link`, if attached)."""
        if body in self.links:
            return self.links[body]
        if link is not None and link in self.links:
            return self.links[link]
        return self.padding

    def scale_of(self, body: str, link: str | None = None) -> float:
        """Scale of link or attached body `body` (carried by `link`, if attached)."""
        if body in self.scale:
            return self.scale[body]
        return self.scale.get(link, 1.0) if link is not None else 1.0

    def merged(self, other: CollisionPadding) -> CollisionPadding:
        """Padding with `other`'s entries on top (`other.padding` wins unless zero)."""
        return CollisionPadding(
            other.padding or self.padding,
            {**self.links, **other.links},
            {**self.scale, **other.scale},
        )

    def to_dict(self) -> dict[str, Any]:
        """The padding as JSON-ready values."""
        return {
            "padding": self.padding,
            "link_padding": dict(self.links),
            "link_scale": dict(self.scale),
        }


__all__ = ["AttachedBody", "CollisionPadding"]
