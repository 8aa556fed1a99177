"""IK target files: `{"targets": [{"xyz": [x, y, z], "quat": [qx, qy, qz, qw]}, ...]}`.

Read by `planner ik --targets`; JSON (Python's `json`, fast on large files), each target a
pose with both parts given. Errors name the file and the target's index and key.
"""

from __future__ import annotations

import json
import os

import numpy as np

from planner.errors import InputError, MissingKey, SceneFileError
from planner.io.poses import read_pose
from planner.io.yamlio import check_keys, mapping, sequence

MAX_TARGET_FILE_BYTES = 256 * 2**20  # a larger targets file is refused before it is parsed
TARGET_KEYS = {"xyz", "quat"}


def _no_duplicates(path: str):
    def hook(pairs):
        seen = {}
        for k, v in pairs:
            if k in seen:
                raise SceneFileError(path, f"key '{k}' given twice in one object: keep one")
            seen[k] = v
        return seen

    return hook


def read_ik_targets(path: str | os.PathLike) -> np.ndarray:
    """The targets of a file as transforms (N, 4, 4), in the file's order."""
    path = os.fspath(path)
    try:
        if os.path.getsize(path) > MAX_TARGET_FILE_BYTES:
            raise SceneFileError(path, f"larger than {MAX_TARGET_FILE_BYTES // 2**20} MB: refused")
        with open(path, encoding="utf-8-sig") as f:
            d = json.load(f, object_pairs_hook=_no_duplicates(path))
    except FileNotFoundError:
        raise SceneFileError(path, "file not found") from None
    except IsADirectoryError:
        raise SceneFileError(path, "is a folder, not a file") from None
    except UnicodeDecodeError:
        raise SceneFileError(path, "not a UTF-8 text file") from None
    except json.JSONDecodeError as e:
        raise SceneFileError(
            path, f"malformed JSON at line {e.lineno}, column {e.colno}: {e.msg}"
        ) from None
    except OSError as e:
        raise SceneFileError(path, f"cannot be read ({e.strerror or e})") from None
    try:
        d = check_keys(mapping(d, "the top level"), {"targets"}, "the top level")
        if "targets" not in d:
            raise MissingKey("targets", "the top level")
        items = sequence(d["targets"], "targets")
        poses = np.empty((len(items), 4, 4))
        for i, t in enumerate(items):
            where = f"targets[{i}]"
            check_keys(t, TARGET_KEYS, where)
            for key in ("xyz", "quat"):
                if key not in t:
                    raise MissingKey(key, where)
            poses[i] = read_pose(t, where)
    except SceneFileError:
        raise
    except InputError as e:
        raise SceneFileError(path, str(e)) from e
    return poses


__all__ = ["MAX_TARGET_FILE_BYTES", "TARGET_KEYS", "read_ik_targets"]
