"""Reading YAML documents (scenes, MoveIt messages, experiment specs) and checking their keys.

Every reader goes through here so that the same mistakes give the same clear errors:
the file (not found, unreadable, too large, malformed YAML, a key given twice, aliases
that expand without bound), the key (unknown: the known ones are listed; missing), or
the value (wrong type or length, non-finite). Values are quoted with
`planner.errors.quote`, so a message stays one short line whatever the value is.

Numbers are read as the tools that write these files read them. PyYAML follows YAML
1.1, whose floats need a dot: `5e0`, `1E-3`, `-.5` and `+1e3` would be strings there,
while YAML 1.2 (its core schema) and ROS 2's parameter reader, through which MoveIt
loads `joint_limits.yaml`, read them as floats. Here floats follow YAML 1.2. Integers
keep YAML 1.1's decimal, `0x` hexadecimal and leading-zero octal forms, which ROS 2
reads the same way (C's `strtol` with base 0). Forms of YAML 1.1 that neither YAML 1.2
nor ROS 2 read as numbers are strings: digit separators (`1_000`), base 60 (`1:30`)
and binary (`0b101`), so a reader refuses them as MoveIt does; so are dates
(`2001-12-14`). Booleans (`yes`, `on`, ...) and nulls are YAML 1.1's, which ROS 2 also
reads.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import IO, Any, TypeVar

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

_INT_TAG = "tag:yaml.org,2002:int"
_FLOAT_TAG = "tag:yaml.org,2002:float"
_TIMESTAMP_TAG = "tag:yaml.org,2002:timestamp"
# YAML 1.1's decimal, octal (leading 0) and hexadecimal integers, without digit separators
INT_PATTERN = re.compile(r"^[-+]?(?:0|[1-9][0-9]*|0[0-7]+|0x[0-9a-fA-F]+)$")
# YAML 1.2 core schema floats (tried after the integers, which they also match)
FLOAT_PATTERN = re.compile(
    r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
    r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"
)

T = TypeVar("T")


def _number_resolvers(
    base: type[yaml.resolver.BaseResolver],
) -> dict[str | None, list[tuple[str, re.Pattern[str]]]]:
    """`base`'s implicit resolvers with the integers and floats described above, no dates."""
    replaced = (_INT_TAG, _FLOAT_TAG, _TIMESTAMP_TAG)
    table = {
        first: [(tag, rx) for tag, rx in resolvers if tag not in replaced]
        for first, resolvers in base.yaml_implicit_resolvers.items()
    }
    for tag, pattern, firsts in (
        (_INT_TAG, INT_PATTERN, "-+0123456789"),
        (_FLOAT_TAG, FLOAT_PATTERN, "-+.0123456789"),
    ):
        for first in firsts:
            table.setdefault(first, []).append((tag, pattern))
    return table


class _Loader(_SafeLoader):  # type: ignore[misc, valid-type]
    """`yaml.safe_load` that refuses duplicate keys and documents whose aliases expand too far.

    Numbers resolve as the module's docstring says.
    """

    yaml_implicit_resolvers = _number_resolvers(_SafeLoader)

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


class _Dumper(yaml.SafeDumper):
    """`yaml.safe_dump` that quotes every string `load_yaml` would read as another type.

    PyYAML's own emitter, as `yaml.safe_dump` uses: libyaml's refuses `width=math.inf`.
    """

    yaml_implicit_resolvers = _number_resolvers(yaml.SafeDumper)


def load_yaml(path: str | os.PathLike) -> Any:
    """`yaml.safe_load` of a file, bounded and strict, with errors that name the file.

    Refused: files over `MAX_FILE_BYTES`, a key given twice in one mapping, documents
    nested deeper than `MAX_DEPTH` or whose aliases expand past `MAX_NODES` values or
    refer to themselves. Numbers as the module's docstring says (YAML 1.2 floats).
    """
    path = os.fspath(path)
    return loads_yaml(_read_text(path), path)


def loads_yaml(text: str, path: str) -> Any:
    """`load_yaml` of a document held in a string; `path` names it in errors."""
    if len(text.encode("utf-8")) > MAX_FILE_BYTES:
        raise SceneFileError(path, f"larger than {MAX_FILE_BYTES // 2**20} MB: refused")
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


def dump_yaml(data: Any, stream: IO[str], **options: Any) -> None:
    """`yaml.safe_dump` of `data` to `stream`, read back the same by `load_yaml`.

    A string that looks like a number to YAML 1.2 (`5e0`, an object named `1E3`) is
    quoted, so that `load_yaml` and MoveIt read it back as a string.
    """
    yaml.dump(data, stream, Dumper=_Dumper, **options)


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
