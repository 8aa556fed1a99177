"""A DH robot from a scene's `robot: {dh: ...}` mapping (see docs/kinematics.md)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from planner.errors import InvalidValue, MissingKey
from planner.io.poses import read_pose
from planner.io.yamlio import check_keys, number
from planner.model.dh import CONVENTIONS, ROW_KINDS, DhRow, DhTable, robot_from_dh
from planner.model.robot import Robot

DH_KEYS = {"convention", "joints", "base", "tool", "link_radius", "group"}
ROW_KEYS = {"a", "alpha", "d", "theta", "type", "lower", "upper", "name"}


def dh_table_from_spec(spec: Mapping[str, Any]) -> DhTable:
    """A `DhTable` from the scene's `dh:` mapping (see docs/kinematics.md)."""
    where = "robot.dh"
    check_keys(spec, DH_KEYS, where)
    if "joints" not in spec:
        raise MissingKey("joints", where)
    convention = spec.get("convention", "modified")
    if convention not in CONVENTIONS:
        raise InvalidValue(f"{where}.convention", f"'{convention}' is not one of {CONVENTIONS}")
    rows_spec = spec["joints"]
    if not isinstance(rows_spec, list) or not rows_spec:
        raise InvalidValue(f"{where}.joints", "expected a non-empty list of rows")
    rows = []
    for i, r in enumerate(rows_spec):
        w = f"{where}.joints[{i}]"
        check_keys(r, ROW_KEYS, w)
        kind = r.get("type", "revolute")
        if kind not in ROW_KINDS:
            raise InvalidValue(f"{w}.type", f"'{kind}' is not one of {ROW_KINDS}")
        default = (-np.pi, np.pi) if kind == "revolute" else (-1.0, 1.0)
        name = r.get("name")
        if name is not None and not isinstance(name, str):
            raise InvalidValue(f"{w}.name", f"expected a string, got {name!r}")
        rows.append(
            DhRow(
                a=number(r.get("a", 0.0), f"{w}.a"),
                alpha=number(r.get("alpha", 0.0), f"{w}.alpha"),
                d=number(r.get("d", 0.0), f"{w}.d"),
                theta=number(r.get("theta", 0.0), f"{w}.theta"),
                kind=kind,
                lower=number(r.get("lower", default[0]), f"{w}.lower"),
                upper=number(r.get("upper", default[1]), f"{w}.upper"),
                name=name,
            )
        )
    return DhTable(
        tuple(rows),
        convention,
        read_pose(spec.get("base"), f"{where}.base"),
        read_pose(spec.get("tool"), f"{where}.tool"),
    )


def robot_from_dh_spec(spec: Mapping[str, Any], name: str | None = None) -> Robot:
    """The `Robot` a scene declares with `robot: {dh: ...}` (see docs/kinematics.md)."""
    table = dh_table_from_spec(spec)
    radius = spec.get("link_radius")
    if radius is not None:
        radius = number(radius, "robot.dh.link_radius")
    group = spec.get("group", "arm")
    if not isinstance(group, str):
        raise InvalidValue("robot.dh.group", f"expected a string, got {group!r}")
    return robot_from_dh(table, name or "dh_robot", link_radius=radius, group=group)


__all__ = ["dh_table_from_spec", "robot_from_dh_spec"]
