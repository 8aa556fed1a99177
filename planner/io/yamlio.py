"""Reading YAML documents (scenes, MoveIt messages, experiment specs) and checking their keys.

Every reader goes through here so that the same mistakes give the same clear errors:
the file (not found, unreadable, too large, malformed YAML, a key given twice, aliases
that expand without bound), the key (unknown: the known ones are listed; missing), or
the value (wrong type or length, non-finite). Values are quoted with
`planner.errors.quote`, so a message stays one short line whatever the value is.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any, TypeVar

import numpy as np
import yaml

from planner.errors import (
    DuplicateKey,
    InvalidValue,
    MissingKey,
    SceneFileError,
    UnknownKey,
    UnknownName,
    clip,
    quote,
)

_SafeLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # safe_load, with libyaml if present

MAX_FILE_BYTES = 2 * 2**20  # a larger input file is refused before it is parsed
MAX_NODES = 1_000_000  # YAML nodes of a document once its aliases are expanded
MAX_DEPTH = 100  # levels of nested lists and mappings
_MERGE_TAG = "tag:yaml.org,2002:merge"

T = TypeVar("T")


class _Loader(_SafeLoader):  # type: ignore[misc, valid-type]
    """`yaml.safe_load` that refuses duplicate keys and documents whose aliases expand too far."""

    def __init__(self, stream: str, path: str):
        super().__init__(stream)
        self.path = path

    def get_single_data(self) -> Any:
        """Compose the document, bound its expanded size, then build the Python objects."""
        node = self.get_single_node()
        if node is None:
            return None
        _check_expansion(node, self.path)
        return self.construct_document(node)

    def construct_mapping(self, node: yaml.Node, deep: bool = False) -> dict[Any, Any]:
        """A mapping, refusing a key given twice (merge keys `<<` may be overridden)."""
        if isinstance(node, yaml.MappingNode):
            first_line: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == _MERGE_TAG or not isinstance(key_node, yaml.ScalarNode):
                    continue
                key = self.construct_object(key_node)
                line = key_node.start_mark.line + 1
                try:
                    if key in first_line:
                        raise DuplicateKey(self.path, str(key), line, first_line[key])
                    first_line[key] = line
                except TypeError:  # unhashable: the base class reports it
                    continue
        return super().construct_mapping(node, deep=deep)


def _children(node: yaml.Node) -> Iterator[yaml.Node]:
    if isinstance(node, yaml.SequenceNode):
        yield from node.value
    elif isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            yield k
            yield v


def _check_expansion(root: yaml.Node, path: str) -> None:
    """Raise if the expanded document is too large or too deep, or holds a recursive alias.

    Too large: more than `MAX_NODES` values once aliases are expanded; too deep: more
    than `MAX_DEPTH` levels. A few hundred bytes of nested aliases ("billion laughs")
    expand to billions of values; counting is linear in the distinct nodes (each is
    sized once), so the check itself stays cheap.
    """
    size: dict[int, int] = {}
    open_nodes: set[int] = set()
    stack: list[tuple[yaml.Node, bool, int]] = [(root, False, 0)]
    while stack:
        node, closing, depth = stack.pop()
        key = id(node)
        line = node.start_mark.line + 1
        if closing:
            open_nodes.discard(key)
            size[key] = 1 + sum(size[id(c)] for c in _children(node))
            if size[key] > MAX_NODES:
                raise SceneFileError(
                    path,
                    f"the document expands to more than {MAX_NODES:,} values "
                    f"(through aliases, line {line}): refused",
                )
            continue
        if key in size:
            continue
        if key in open_nodes:
            raise SceneFileError(path, f"recursive alias at line {line}: refused")
        if depth > MAX_DEPTH:
            raise SceneFileError(path, f"nested more than {MAX_DEPTH} levels deep (line {line})")
        open_nodes.add(key)
        stack.append((node, True, depth))
        stack.extend((c, False, depth + 1) for c in _children(node) if id(c) not in size)


def _yaml_problem(e: yaml.YAMLError) -> str:
    """A one-line description of a YAML error, with its line and column."""
    mark = getattr(e, "problem_mark", None)
    if isinstance(e, yaml.MarkedYAMLError) and mark is not None:
        what = "; ".join(str(x) for x in (e.context, e.problem) if x)
        return f"malformed YAML at line {mark.line + 1}, column {mark.column + 1}: {clip(what)}"
    return f"malformed YAML ({clip(str(e))})"


def _read_text(path: str) -> str:
    """The file's text (UTF-8), refusing a file larger than `MAX_FILE_BYTES`."""
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise SceneFileError(path, "file not found") from None
    except IsADirectoryError:
        raise SceneFileError(path, "is a folder, not a file") from None
    except OSError as e:
        raise SceneFileError(path, f"cannot be read ({e.strerror or e})") from None
    if len(data) > MAX_FILE_BYTES:
        raise SceneFileError(
            path, f"larger than {MAX_FILE_BYTES // 2**20} MB: refused (see docs/scene-format.md)"
        )
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise SceneFileError(path, "not a UTF-8 text file") from None


def load_yaml(path: str | os.PathLike) -> Any:
    """`yaml.safe_load` of a file, bounded and strict, with errors that name the file.

    Refused: files over `MAX_FILE_BYTES`, a key given twice in one mapping, documents
    nested deeper than `MAX_DEPTH` or whose aliases expand past `MAX_NODES` values or
    refer to themselves.
    """
    path = os.fspath(path)
    text = _read_text(path)
    loader = _Loader(text, path)
    try:
        return loader.get_single_data()
    except yaml.YAMLError as e:
        raise SceneFileError(path, _yaml_problem(e)) from None
    except RecursionError:
        raise SceneFileError(path, "nested too deeply") from None
    except ValueError as e:  # a value YAML matched but Python cannot build (a 5000-digit int)
        raise SceneFileError(path, f"cannot read a value ({clip(str(e))})") from None
    finally:
        loader.dispose()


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


def sequence(v: Any, where: str) -> list[Any]:
    """`v` if it is a list; None (an absent or empty entry) is the empty list."""
    if v is None:
        return []
    if not isinstance(v, list):
        raise InvalidValue(where, f"expected a list, got {quote(v)}")
    return v


def name(v: Any, where: str) -> str:
    """A name (joint, link, object, group): a non-empty string; a number is taken as its text."""
    if isinstance(v, int | float) and not isinstance(v, bool):
        v = str(v)
    if not isinstance(v, str) or not v:
        raise InvalidValue(where, f"expected a name, got {quote(v)}")
    return v


def check_keys(d: Any, known: set[str], where: str) -> Mapping[str, Any]:
    """`d` if it is a mapping whose keys are all in `known`; else an error listing them."""
    d = mapping(d, where)
    for k in d:
        if k not in known:
            raise UnknownKey(str(k), where, known)
    return d


def _finite(x: Any) -> bool:
    """True for an int or float (not a bool) that is finite as a float."""
    if isinstance(x, bool) or not isinstance(x, int | float):
        return False
    try:
        return math.isfinite(x)
    except OverflowError:  # an int beyond the float range
        return False


def numbers(v: Any, n: int | None, where: str) -> np.ndarray:
    """A list of `n` finite numbers (any length if `n` is None) as a float array."""
    if (
        not isinstance(v, Sequence)
        or isinstance(v, str | bytes)
        or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
    ):
        raise InvalidValue(where, f"expected a list of numbers, got {quote(v)}")
    if n is not None and len(v) != n:
        raise InvalidValue(where, f"expected {n} numbers, got {len(v)}")
    if not all(_finite(x) for x in v):
        raise InvalidValue(where, f"non-finite value in {quote(list(v))}")
    return np.asarray(v, dtype=float)


def number(v: Any, where: str) -> float:
    """A finite number (not a bool)."""
    if not _finite(v):
        raise InvalidValue(where, f"expected a finite number, got {quote(v)}")
    return float(v)


def positive(v: Any, where: str) -> float:
    """A positive finite number."""
    if not _finite(v) or v <= 0:
        raise InvalidValue(where, f"expected a positive number, got {quote(v)}")
    return float(v)


def integer(v: Any, where: str, *, minimum: int = 0, maximum: int | None = None) -> int:
    """An integer (not a bool) in [minimum, maximum]."""
    if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
        raise InvalidValue(where, f"expected an integer >= {minimum}, got {quote(v)}")
    if maximum is not None and v > maximum:
        raise InvalidValue(where, f"expected an integer <= {maximum}, got {quote(v)}")
    return v


def text(v: Any, where: str) -> str:
    """A string (YAML may read `description: 12` or `description: [a]`: refused)."""
    if not isinstance(v, str):
        raise InvalidValue(where, f"expected a string, got {quote(v)}")
    return v
