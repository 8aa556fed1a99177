"""Constraints from a scene file's `constraints:` entry (see docs/constraints.md)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from planner.constraints.axis import AxisConstraint
from planner.constraints.base import Constraint
from planner.constraints.line import LineConstraint
from planner.constraints.orientation import OrientationConstraint
from planner.constraints.plane import PlaneConstraint
from planner.constraints.point import PointConstraint
from planner.constraints.relative_pose import RelativePoseConstraint
from planner.constraints.tsr import TsrConstraint
from planner.errors import InvalidValue, MissingKey, UnknownKey
from planner.io.poses import read_pose
from planner.io.yamlio import check_keys, number, numbers
from planner.io.yamlio import name as read_name
from planner.model.robot import Robot
from planner.planning.settings import ConstrainedSettings


def _keys(d: Any, known: set[str], required: set[str], where: str) -> Mapping[str, Any]:
    d = check_keys(d, known, where)
    for k in sorted(required):
        if k not in d:
            raise MissingKey(k, where)
    return d


def _angle(d: Mapping[str, Any], name: str, where: str, default: float = 0.0) -> float:
    """`name` [rad] or `name_deg` [deg]."""
    if name in d and f"{name}_deg" in d:
        raise InvalidValue(where, f"give {name} or {name}_deg, not both")
    if f"{name}_deg" in d:
        return float(np.deg2rad(number(d[f"{name}_deg"], f"{where}.{name}_deg")))
    return number(d.get(name, default), f"{where}.{name}")


def _angles(d: Mapping[str, Any], name: str, n: int, where: str) -> np.ndarray | None:
    if name in d and f"{name}_deg" in d:
        raise InvalidValue(where, f"give {name} or {name}_deg, not both")
    if f"{name}_deg" in d:
        return np.deg2rad(numbers(d[f"{name}_deg"], n, f"{where}.{name}_deg"))
    if name in d:
        return numbers(d[name], n, f"{where}.{name}")
    return None


_COMMON = {"type", "name", "tolerance"}


def _common(d: Mapping[str, Any], where: str) -> dict[str, Any]:
    out: dict[str, Any] = {"name": str(d.get("name") or "")}
    if "tolerance" in d:
        out["tolerance"] = number(d["tolerance"], f"{where}.tolerance")
    return out


def _orientation(robot: Robot, d, where):
    d = _keys(
        d,
        _COMMON | {"frame", "target", "axis_tolerances", "axis_tolerances_deg", "parameterization"},
        {"frame", "target"},
        where,
    )
    tol = _angles(d, "axis_tolerances", 3, where)
    return OrientationConstraint(
        robot,
        read_name(d["frame"], f"{where}.frame"),
        read_pose(d["target"], f"{where}.target"),
        axis_tolerances=(0.0, 0.0, 0.0) if tol is None else tol,
        parameterization=str(d.get("parameterization", "rotation_vector")),
        **_common(d, where),
    )


def _axis(robot: Robot, d, where):
    d = _keys(
        d,
        _COMMON | {"frame", "axis", "direction", "angle", "angle_deg"},
        {"frame", "axis", "direction"},
        where,
    )
    return AxisConstraint(
        robot,
        read_name(d["frame"], f"{where}.frame"),
        numbers(d["axis"], 3, f"{where}.axis"),
        numbers(d["direction"], 3, f"{where}.direction"),
        angle=_angle(d, "angle", where),
        **_common(d, where),
    )


def _plane(robot: Robot, d, where):
    d = _keys(
        d,
        _COMMON | {"frame", "point", "normal", "offset", "bounds"},
        {"frame", "point", "normal"},
        where,
    )
    bounds = numbers(d.get("bounds", [0, 0]), 2, f"{where}.bounds")
    return PlaneConstraint(
        robot,
        read_name(d["frame"], f"{where}.frame"),
        numbers(d["point"], 3, f"{where}.point"),
        numbers(d["normal"], 3, f"{where}.normal"),
        offset=numbers(d.get("offset", [0, 0, 0]), 3, f"{where}.offset"),
        bounds=(float(bounds[0]), float(bounds[1])),
        **_common(d, where),
    )


def _line(robot: Robot, d, where):
    d = _keys(
        d,
        _COMMON | {"frame", "point", "direction", "offset", "radius"},
        {"frame", "point", "direction"},
        where,
    )
    return LineConstraint(
        robot,
        read_name(d["frame"], f"{where}.frame"),
        numbers(d["point"], 3, f"{where}.point"),
        numbers(d["direction"], 3, f"{where}.direction"),
        offset=numbers(d.get("offset", [0, 0, 0]), 3, f"{where}.offset"),
        radius=number(d.get("radius", 0.0), f"{where}.radius"),
        **_common(d, where),
    )


def _point(robot: Robot, d, where):
    d = _keys(
        d,
        _COMMON | {"frame", "target", "offset", "lower", "upper", "radius"},
        {"frame", "target"},
        where,
    )
    return PointConstraint(
        robot,
        read_name(d["frame"], f"{where}.frame"),
        numbers(d["target"], 3, f"{where}.target"),
        offset=numbers(d.get("offset", [0, 0, 0]), 3, f"{where}.offset"),
        lower=numbers(d["lower"], 3, f"{where}.lower") if "lower" in d else None,
        upper=numbers(d["upper"], 3, f"{where}.upper") if "upper" in d else None,
        radius=number(d["radius"], f"{where}.radius") if "radius" in d else None,
        **_common(d, where),
    )


def _tsr(robot: Robot, d, where):
    d = _keys(d, _COMMON | {"frame", "T0_w", "Tw_e", "bounds"}, {"frame", "T0_w", "bounds"}, where)
    B = d["bounds"]
    if not isinstance(B, list) or len(B) != 6:
        raise InvalidValue(
            f"{where}.bounds", "expected 6 [lower, upper] pairs (x, y, z, roll, pitch, yaw)"
        )
    Bw = np.array([numbers(b, 2, f"{where}.bounds[{i}]") for i, b in enumerate(B)])
    return TsrConstraint(
        robot,
        read_name(d["frame"], f"{where}.frame"),
        read_pose(d["T0_w"], f"{where}.T0_w"),
        read_pose(d.get("Tw_e"), f"{where}.Tw_e"),
        Bw,
        **_common(d, where),
    )


def _relative(robot: Robot, d, where):
    d = _keys(
        d,
        _COMMON | {"frame_a", "frame_b", "pose", "tolerances"},
        {"frame_a", "frame_b", "pose"},
        where,
    )
    tol = numbers(d["tolerances"], 6, f"{where}.tolerances") if "tolerances" in d else np.zeros(6)
    return RelativePoseConstraint(
        robot,
        read_name(d["frame_a"], f"{where}.frame_a"),
        read_name(d["frame_b"], f"{where}.frame_b"),
        read_pose(d["pose"], f"{where}.pose"),
        tolerances=tol,
        **_common(d, where),
    )


TYPES = {
    "orientation": _orientation,
    "axis": _axis,
    "plane": _plane,
    "line": _line,
    "point": _point,
    "tsr": _tsr,
    "relative_pose": _relative,
}


def constraint_from_spec(robot: Robot, d: Any, where: str = "constraint") -> Constraint:
    """One constraint from its mapping (`type:` one of `TYPES`)."""
    if not isinstance(d, Mapping) or "type" not in d:
        raise MissingKey("type", where)
    kind = d["type"]
    if kind not in TYPES:
        raise InvalidValue(f"{where}.type", f"'{kind}' is not one of {', '.join(sorted(TYPES))}")
    return TYPES[kind](robot, d, where)


@dataclass(frozen=True)
class ConstraintSpec:
    """A scene's `constraints:` entry, read: the constraints, and the settings it asks for."""

    constraints: tuple[Constraint, ...]
    settings: ConstrainedSettings | None = None  # None: the defaults


def constrained_settings_from_mapping(values: Mapping[str, Any] | None) -> ConstrainedSettings:
    """Typed settings from a scene's `constraints:` mapping (its keys other than `items`)."""
    known = {f.name for f in fields(ConstrainedSettings)} - {"nullspace"}
    kwargs: dict[str, Any] = {}
    for k, v in dict(values or {}).items():
        key = "lambda_" if k == "lambda" else k
        if key not in known:
            raise UnknownKey(k, "constraints settings", known)
        kwargs[key] = v
    return ConstrainedSettings(**kwargs)


def constraints_from_spec(robot: Robot, spec: Any) -> ConstraintSpec:
    """The `constraints:` entry of a scene: a list of constraints, or a mapping with `items:`.

    The mapping form also holds the constrained planning settings
    (`planner.planning.constrained.ConstrainedSettings`: `space`, `projection`, ...).
    """
    items = spec
    settings = None
    if isinstance(spec, Mapping):
        if "items" not in spec:
            raise MissingKey("items", "constraints")
        items = spec["items"]
        settings = constrained_settings_from_mapping(
            {k: v for k, v in spec.items() if k != "items"}
        )
    if not isinstance(items, list) or not items:
        raise InvalidValue("constraints", "expected a non-empty list of constraints")
    constraints = tuple(
        constraint_from_spec(robot, d, f"constraints[{i}]") for i, d in enumerate(items)
    )
    return ConstraintSpec(constraints, settings)
