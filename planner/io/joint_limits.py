"""MoveIt `joint_limits.yaml` files and the scene's `limits:` block, read into a `JointLimitsSpec`.

The file's format is MoveIt's (`moveit_configs_utils`, `joint_limits_interface`):

```yaml
default_velocity_scaling_factor: 0.1
default_acceleration_scaling_factor: 0.1
joint_limits:
  panda_joint1: {has_velocity_limits: true, max_velocity: 2.175,
                 has_acceleration_limits: true, max_acceleration: 15.0,
                 has_jerk_limits: true, max_jerk: 7500.0}
```

A `max_*` value counts when its `has_*_limits` is true, or when the entry gives the value
without its flag (the scene's short form `{max_acceleration: 15}`); `has_*: false`
entries are ignored, as MoveIt ignores them. Position, effort and soft limits are
accepted and not used (positions come from the URDF). Joint names are checked against
the robot when the limits are applied (`planner.trajectory.limits.robot_limits`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

from planner.errors import InvalidValue
from planner.io.yamlio import check_keys, load_document, mapping
from planner.trajectory.limits import JointLimitEntry, JointLimitsSpec, check_limit, check_scaling

FILE_KEYS = {
    "joint_limits",
    "default_velocity_scaling_factor",
    "default_acceleration_scaling_factor",
}
ENTRY_KEYS = {
    "has_position_limits",
    "min_position",
    "max_position",
    "has_velocity_limits",
    "max_velocity",
    "has_acceleration_limits",
    "max_acceleration",
    "has_deceleration_limits",
    "max_deceleration",
    "has_jerk_limits",
    "max_jerk",
    "has_effort_limits",
    "max_effort",
    "angle_wraparound",
    "has_soft_limits",
    "k_position",
    "k_velocity",
    "soft_lower_limit",
    "soft_upper_limit",
}
SCENE_LIMITS_KEYS = {
    "file",
    "joint_limits",
    "max_velocity_scaling_factor",
    "max_acceleration_scaling_factor",
}
_USED = (
    ("velocity", "has_velocity_limits", "max_velocity"),
    ("acceleration", "has_acceleration_limits", "max_acceleration"),
    ("jerk", "has_jerk_limits", "max_jerk"),
)


def _value(entry: Mapping[str, Any], flag: str, key: str, where: str) -> float | None:
    """`entry[key]` if the entry gives it and does not switch it off with `flag: false`."""
    has = entry.get(flag)
    if has is not None and not isinstance(has, bool):
        raise InvalidValue(f"{where}.{flag}", f"expected true or false, got {has!r}")
    if has is False or key not in entry:
        if has is True:
            raise InvalidValue(where, f"{flag} is true but {key} is missing")
        return None
    v = entry[key]
    check_limit(v, f"{where}.{key}")
    return float(v)


def read_entry(entry: Any, where: str) -> JointLimitEntry:
    """One joint's mapping of `joint_limits:`."""
    entry = check_keys(entry, ENTRY_KEYS, where)
    v, a, j = (_value(entry, flag, key, where) for _, flag, key in _USED)
    return JointLimitEntry(v, a, j)


def read_entries(d: Any, where: str) -> dict[str, JointLimitEntry]:
    """The `joint_limits:` mapping: joint name -> entry."""
    d = mapping(d or {}, where)
    return {str(name): read_entry(e, f"{where}.{name}") for name, e in d.items()}


def _scaling(v: Any, where: str) -> float | None:
    """A scaling factor of a file or scene: None when absent or 0 (MoveIt: not given)."""
    if v is None:
        return None
    return check_scaling(v, where) if v != 0 else None


def joint_limits_from_mapping(d: Mapping[str, Any], path: str) -> JointLimitsSpec:
    """A parsed `joint_limits.yaml` document."""
    check_keys(d, FILE_KEYS, "joint limits file")
    return JointLimitsSpec(
        read_entries(d.get("joint_limits"), "joint_limits"),
        _scaling(d.get("default_velocity_scaling_factor"), "default_velocity_scaling_factor"),
        _scaling(
            d.get("default_acceleration_scaling_factor"), "default_acceleration_scaling_factor"
        ),
        source=path,
    )


def read_joint_limits(path: str | os.PathLike) -> JointLimitsSpec:
    """Read a MoveIt `joint_limits.yaml`; errors name the file, the joint and the key."""
    return load_document(path, joint_limits_from_mapping)


def scene_limits(d: Any, base: str) -> JointLimitsSpec:
    """The scene's `limits:` block, read.

    An optional `file:` (a joint_limits.yaml, relative to the scene), inline
    `joint_limits:` entries on top of it, and MoveIt's two scaling factors.
    """
    d = check_keys(d, SCENE_LIMITS_KEYS, "limits")
    spec = JointLimitsSpec(source="scene")
    if d.get("file"):
        path = os.path.expanduser(str(d["file"]))
        spec = read_joint_limits(path if os.path.isabs(path) else os.path.join(base, path))
    inline = JointLimitsSpec(
        read_entries(d.get("joint_limits"), "limits.joint_limits"),
        _scaling(d.get("max_velocity_scaling_factor"), "limits.max_velocity_scaling_factor"),
        _scaling(
            d.get("max_acceleration_scaling_factor"), "limits.max_acceleration_scaling_factor"
        ),
        source="scene limits",
    )
    return spec.merged(inline)


__all__ = [
    "ENTRY_KEYS",
    "FILE_KEYS",
    "SCENE_LIMITS_KEYS",
    "joint_limits_from_mapping",
    "read_entries",
    "read_entry",
    "read_joint_limits",
    "scene_limits",
]
