"""The exact check, called back from compiled code.

A compiled loop (the certification kernel, the compiled RRT-Connect) decides what the
spheres can; for the rest it calls `call(token, kind, q, marks)`, which leaves compiled
code (`numba.objmode`, about 1 us on top of the query) and asks the checker registered
under `token` (`CompiledDecisions.exact_query`):

- VALID: the exact check of state q;
- OPEN_VALID: the exact check of only the pairs k with marks[k] > 0 at q, the pairs the
  spheres left open, the largest mark (deepest sphere overlap) first;
- DISTANCES, EXACT_DISTANCES: lower bounds on the distances of the pairs k with
  marks[k] > 0 (hulls, or the exact geometry), written into marks; marks[k] is the
  clearance wanted (a bound may stop there).

The marked pairs are listed in compiled code and handed over with the marks (`pairs`:
for OPEN_VALID the largest mark first, otherwise in index order), so the Python side
does no numpy selection or sorting per query: about 3-5 us of a 10-20 us query.

Pairs are numbered as the checker's `pairs`. The kinds are compiled into the callers'
caches; the package-wide cache stamp (`planner.collision.jit`) recompiles them when this
file changes.

Tokens, not objects, cross into compiled code: numba cannot hold a Python object, and a
token per run keeps concurrent runs apart.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Protocol

import numba
import numpy as np

from planner.collision.jit import compiled

VALID, OPEN_VALID, DISTANCES, EXACT_DISTANCES = 0, 1, 2, 3


class ExactQuery(Protocol):
    """What a token answers: `CompiledDecisions.exact_query`, or a wrapper of it."""

    def exact_query(self, kind: int, q: np.ndarray, marks: np.ndarray, pairs: np.ndarray) -> int:
        """The answer of query `kind` at q (see the kinds above); `pairs` the marked pairs."""
        ...


_CHECKERS: dict[int, ExactQuery] = {}
_TOKENS = itertools.count(1)


@contextmanager
def registered(checker: ExactQuery) -> Iterator[int]:
    """A token for `checker` (a `CompiledDecisions`, or a wrapper) while the block runs."""
    token = next(_TOKENS)
    _CHECKERS[token] = checker
    try:
        yield token
    finally:
        del _CHECKERS[token]


def _answer(token: int, kind: int, q: np.ndarray, marks: np.ndarray, pairs: np.ndarray) -> int:
    return int(_CHECKERS[token].exact_query(kind, q, marks, pairs))


@compiled
def marked_pairs(kind, marks):  # pragma: no cover - compiled
    """The pairs k with marks[k] > 0, in the order `call` hands them over.

    For OPEN_VALID the largest mark first (ties in index order), otherwise in index order.
    """
    out = np.empty(marks.shape[0], dtype=np.int64)
    n = 0
    for k in range(marks.shape[0]):
        if marks[k] > 0.0:
            j = n
            if kind == OPEN_VALID:  # insertion: few pairs are ever open at once
                while j > 0 and marks[out[j - 1]] < marks[k]:
                    out[j] = out[j - 1]
                    j -= 1
            out[j] = k
            n += 1
    return out[:n]


@compiled
def call(token, kind, q, marks):  # pragma: no cover - compiled
    """1 if the query `kind` passes at q for the checker under `token`, else 0."""
    pairs = marked_pairs(kind, marks)
    with numba.objmode(v="int64"):
        v = _answer(token, kind, q, marks, pairs)
    return v


_warmed = False  # the call back is built once per process


def warm_up(checker) -> None:
    """Set up the call back once per process.

    On its first use numba builds the way out of compiled code.
    """
    global _warmed
    if _warmed:
        return
    q = checker.robot.space.neutral()
    counts = checker.checks, checker.exact_checks
    with registered(checker) as token:
        call(token, VALID, q, np.zeros(len(checker.pairs)))
        call(token, OPEN_VALID, q, np.ones(len(checker.pairs)))
    checker.checks, checker.exact_checks = counts
    _warmed = True


__all__ = [
    "DISTANCES",
    "EXACT_DISTANCES",
    "OPEN_VALID",
    "VALID",
    "call",
    "registered",
    "warm_up",
]
