"""Paths from files: `joint_names` and `path`, as `planner plan --json` writes them.

Any planner's path can be read: `joint_names` may name any subset of the planning
group's joints, in any order; the joints it leaves out keep their start values.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping

import numpy as np

from planner.errors import ResultFileError
from planner.model.robot import Robot

MAX_BYTES = 256 * 1024 * 1024  # a path file larger than this is refused unread


def read_path_file(path_file: str | os.PathLike, robot: Robot, start: np.ndarray) -> np.ndarray:
    """The path (N, dof) in `robot`'s joint order, the unnamed joints at `start` (dof,).

    Raises `ResultFileError` naming the file and the key, joint or row that is wrong.
    """
    where = os.fspath(path_file)
    data = _load(where)
    names = data.get("joint_names")
    rows = data.get("path")
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ResultFileError(where, "'joint_names' must be a list of joint names")
    if not isinstance(rows, list):
        raise ResultFileError(where, "'path' must be a list of configurations")
    index = {n: i for i, n in enumerate(robot.joint_names)}
    seen: set[str] = set()
    for n in names:
        if n not in index:
            known = ", ".join(robot.joint_names)
            raise ResultFileError(
                where, f"joint_names: '{n}' is not a joint of the planning group ({known})"
            )
        if n in seen:
            raise ResultFileError(where, f"joint_names: '{n}' is named twice")
        seen.add(n)
    cols = [index[n] for n in names]
    out = np.tile(np.asarray(start, dtype=float), (len(rows), 1))
    for i, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != len(names):
            raise ResultFileError(
                where, f"path[{i}]: expected {len(names)} numbers (one per joint_names entry)"
            )
        for j, v in enumerate(row):
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ResultFileError(where, f"path[{i}][{j}] ({names[j]}): not a finite number")
        out[i, cols] = row
    if not len(out):
        raise ResultFileError(where, "'path' is empty")
    return out


def _load(where: str) -> Mapping:
    try:
        if os.path.getsize(where) > MAX_BYTES:
            raise ResultFileError(where, f"larger than {MAX_BYTES // 2**20} MB")
        with open(where, encoding="utf-8") as f:
            data = json.load(f)
    except FileNotFoundError:
        raise ResultFileError(where, "file not found") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ResultFileError(where, f"not a JSON path file ({e})") from None
    if not isinstance(data, Mapping) or "path" not in data or "joint_names" not in data:
        raise ResultFileError(where, "expected a JSON object with 'joint_names' and 'path'")
    return data


__all__ = ["read_path_file"]
