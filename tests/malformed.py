"""Malformed inputs for property tests: the bundled scenes and MBM Panda files, mutated.

A mutation is one of: a deleted key, a duplicated key, a value of the wrong type, a
huge or tiny number (NaN, inf, 1e300, a 20-digit integer, ...), an alias to another
value (or a nested "billion laughs" alias), a truncated file, random bytes. The
strategies return the bytes of the mutated file; the tests decide what to run on them.
"""

from __future__ import annotations

import copy
import glob
import os
from dataclasses import dataclass
from typing import Any

import yaml
from hypothesis import strategies as st

from tests.conftest import MBM, SCENES, mbm_available

WRONG_TYPES: tuple[Any, ...] = ("ten", "", [], {}, True, None, [1, "a"], {"x": 1}, [[0.1]])
NUMBERS: tuple[Any, ...] = (
    float("nan"),
    float("inf"),
    float("-inf"),
    1e300,
    -1e300,
    1e-300,
    0,
    -1,
    0.5,
    99999999999999999999,
    2**64,
    10**400,
)
MBM_PROBLEMS = (("box_panda", 1), ("cage_panda", 3), ("table_pick_panda", 2))


@dataclass(frozen=True)
class Source:
    """One input to mutate: a native scene, or one file of a MoveIt scene/request pair."""

    kind: str  # "scene", "moveit-scene" or "moveit-request"
    path: str  # the file that is mutated
    other: str = ""  # MoveIt: the file of the pair that is kept as it is

    def argv(self, mutated: str) -> list[str]:
        """`planner plan` arguments with `mutated` in place of this source's file."""
        if self.kind == "scene":
            return ["plan", mutated]
        scene, request = (
            (mutated, self.other)
            if self.kind == "moveit-scene"
            else (
                self.other,
                mutated,
            )
        )
        return [
            "plan",
            "--urdf",
            os.path.join(MBM, "panda.urdf"),
            "--srdf",
            os.path.join(MBM, "panda.srdf"),
            "--moveit-scene",
            scene,
            "--moveit-request",
            request,
        ]


def sources() -> list[Source]:
    """The bundled scenes, and (when the data is there) a few MBM Panda scene/request pairs."""
    out = [
        Source("scene", p)
        for p in sorted(glob.glob(os.path.join(SCENES, "*.yaml")))
        if _is_scene(p)
    ]
    if mbm_available():
        for family, index in MBM_PROBLEMS:
            folder = os.path.join(MBM, "problems", family)
            scene = os.path.join(folder, f"scene{index:04d}.yaml")
            request = os.path.join(folder, f"request{index:04d}.yaml")
            out += [
                Source("moveit-scene", scene, request),
                Source("moveit-request", request, scene),
            ]
    return out


def _is_scene(path: str) -> bool:
    """True for a native scene (scenes/ may also hold other files, joint limits for one)."""
    with open(path, encoding="utf-8") as f:
        doc = yaml.safe_load(f)
    return isinstance(doc, dict) and "robot" in doc


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path (keys and list indices) to a value of a parsed document, the root first."""
    out = [prefix]
    items = (
        node.items()
        if isinstance(node, dict)
        else enumerate(node)
        if isinstance(node, list)
        else ()
    )
    for k, v in items:
        out += _paths(v, prefix + (k,))
    return out


def _get(node: Any, path: tuple) -> Any:
    for k in path:
        node = node[k]
    return node


def _set(doc: Any, path: tuple, value: Any) -> Any:
    if not path:
        return value
    _get(doc, path[:-1])[path[-1]] = value
    return doc


def _delete(doc: Any, path: tuple) -> Any:
    if path:
        del _get(doc, path[:-1])[path[-1]]
    return doc


def _bomb(depth: int = 8, width: int = 8) -> list:
    """A list that expands to width**depth values; YAML writes it as a few nested aliases."""
    node: list = ["lol"] * width
    for _ in range(depth - 1):
        node = [node] * width
    return node


def _dump(doc: Any) -> bytes:
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=100).encode()


@st.composite
def structural(draw, text: str) -> bytes:
    """Delete a key, replace a value (wrong type, odd number), alias one value to another."""
    doc = yaml.safe_load(text)
    paths = _paths(doc)
    path = draw(st.sampled_from(paths))
    how = draw(st.sampled_from(("delete", "type", "number", "alias", "bomb")))
    doc = copy.deepcopy(doc)
    if how == "delete":
        doc = _delete(doc, path)
    elif how == "type":
        doc = _set(doc, path, copy.deepcopy(draw(st.sampled_from(WRONG_TYPES))))
    elif how == "number":
        doc = _set(doc, path, draw(st.sampled_from(NUMBERS)))
    elif how == "alias":
        target = draw(st.sampled_from(paths))
        if path[: len(target)] != target and target[: len(path)] != path:
            doc = _set(doc, path, _get(doc, target))  # the same object: YAML writes an alias
    else:
        doc = _set(doc, path, _bomb())
    return _dump(doc)


@st.composite
def textual(draw, text: str) -> bytes:
    """Duplicate a `key:` line, truncate the file, or overwrite some bytes at random."""
    data = text.encode()
    how = draw(st.sampled_from(("duplicate", "truncate", "bytes")))
    if how == "duplicate":
        lines = text.splitlines(keepends=True)
        keyed = [
            i for i, line in enumerate(lines) if ":" in line and not line.lstrip().startswith("#")
        ]
        i = draw(st.sampled_from(keyed))
        return "".join(lines[: i + 1] + [lines[i]] + lines[i + 1 :]).encode()
    if how == "truncate":
        return data[: draw(st.integers(0, len(data) - 1))]
    at = draw(st.integers(0, len(data)))
    noise = draw(st.binary(min_size=1, max_size=16))
    return data[:at] + noise + data[at + len(noise) :]


@st.composite
def mutated(draw, source_list: list[Source]) -> tuple[Source, bytes]:
    """A source and the bytes of its file after one mutation."""
    source = draw(st.sampled_from(source_list))
    with open(source.path, encoding="utf-8") as f:
        text = f.read()
    data = draw(st.one_of(structural(text), textual(text)))
    return source, data


__all__ = ["Source", "mutated", "sources"]
