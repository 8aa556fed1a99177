"""Reading YAML documents (scenes, MoveIt messages, experiment specs) and checking their keys.

Every reader goes through here so that the same mistakes give the same clear errors:
the file (not found, malformed YAML), the key (unknown: the known ones are listed;
missing), or the value (wrong type or length, non-finite).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from typing import Any, TypeVar

import numpy as np
import yaml

from planner.errors import InvalidValue, MissingKey, SceneFileError, UnknownKey, UnknownName

_SafeLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # safe_load, with libyaml if present

T = TypeVar("T")


def load_yaml(path: str | os.PathLike) -> Any:
    """`yaml.safe_load` of a file, with errors that name the file."""
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as f:
            return yaml.load(f, Loader=_SafeLoader)
    except FileNotFoundError:
        raise SceneFileError(path, "file not found") from None
    except IsADirectoryError:
        raise SceneFileError(path, "is a folder, not a file") from None
    except yaml.YAMLError as e:
        raise SceneFileError(path, f"malformed YAML ({e})") from None
    except UnicodeDecodeError:
        raise SceneFileError(path, "not a text file") from None


def load_document(path: str | os.PathLike, parse: Callable[[Mapping[str, Any], str], T]) -> T:
    """Load a YAML file whose top level is a mapping and `parse(mapping, path)` it.

    Key and value errors raised while parsing come back as `SceneFileError` naming the
    file, with the original message.
    """
    path = os.fspath(path)
    d = load_yaml(path)
    if d is None:
        raise SceneFileError(path, "empty file")
    if not isinstance(d, Mapping):
        raise SceneFileError(path, f"top level must be a mapping, got {type(d).__name__}")
    try:
        return parse(d, path)
    except (UnknownKey, InvalidValue, MissingKey, UnknownName) as e:
        raise SceneFileError(path, str(e)) from e


def mapping(value: Any, where: str) -> Mapping[str, Any]:
    """`value` if it is a mapping; else an error naming `where`."""
    if not isinstance(value, Mapping):
        raise InvalidValue(where, f"expected a mapping, got {type(value).__name__}")
    return value


def check_keys(d: Any, known: set[str], where: str) -> Mapping[str, Any]:
    """`d` if it is a mapping whose keys are all in `known`; else an error listing them."""
    d = mapping(d, where)
    for k in d:
        if k not in known:
            raise UnknownKey(str(k), where, known)
    return d


def numbers(v: Any, n: int | None, where: str) -> np.ndarray:
    """A list of `n` finite numbers (any length if `n` is None) as a float array."""
    if (
        not isinstance(v, Sequence)
        or isinstance(v, str)
        or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
    ):
        raise InvalidValue(where, f"expected a list of numbers, got {v!r}")
    a = np.asarray(v, dtype=float)
    if n is not None and a.shape != (n,):
        raise InvalidValue(where, f"expected {n} numbers, got {len(v)}")
    if not np.all(np.isfinite(a)):
        raise InvalidValue(where, f"non-finite value in {list(v)!r}")
    return a


def number(v: Any, where: str) -> float:
    """A finite number (not a bool)."""
    if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
        raise InvalidValue(where, f"expected a finite number, got {v!r}")
    return float(v)


def positive(v: Any, where: str) -> float:
    """A positive finite number."""
    if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or v <= 0:
        raise InvalidValue(where, f"expected a positive number, got {v!r}")
    return float(v)
