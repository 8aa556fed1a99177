"""The exact check, called back from compiled code.

A compiled loop (the certification kernel, the compiled RRT-Connect) decides what the
spheres can; for the rest it calls `call(token, kind, q, margins)`, which leaves
compiled code (`numba.objmode`, about 1 us on top of the query) and asks the checker
registered under `token`:

- VALID: the exact check of state q (`CoalChecker.is_valid`);
- OPEN_VALID: the exact check of only the pairs k with margins[k] > 0 at q, the pairs
  the spheres left open, in the order of `HierarchicalChecker.decide_arrays`
  (`HierarchicalChecker.open_valid`);
- DISTANCES, EXACT_DISTANCES: lower bounds on the distances of the pairs k with
  margins[k] > 0, written into margins (`HierarchicalChecker.open_distances`);
- PAIRS_VALID: the exact check of only the pairs k with margins[k] > 0, in pair order
  (`HierarchicalChecker.pairs_open_valid`).

Tokens, not objects, cross into compiled code: numba cannot hold a Python object, and a
token per run keeps concurrent runs apart.
"""

from __future__ import annotations

import itertools
from contextlib import contextmanager

import numba
import numpy as np

# The kinds are compiled into the callers' on-disk caches, which numba keys by the caller's
# own file: a kind keeps its number for good (1 and 2 were margin queries, now unused).
VALID, OPEN_VALID, DISTANCES, EXACT_DISTANCES, PAIRS_VALID = 0, 3, 4, 5, 6

_CHECKERS: dict[int, object] = {}
_TOKENS = itertools.count(1)


@contextmanager
def registered(checker):
    """A token for `checker` (a `HierarchicalChecker`) while the block runs."""
    token = next(_TOKENS)
    _CHECKERS[token] = checker
    try:
        yield token
    finally:
        del _CHECKERS[token]


def _answer(token: int, kind: int, q: np.ndarray, margins: np.ndarray) -> int:
    checker = _CHECKERS[token]
    if kind == VALID:
        checker.exact_checks += 1
        return int(checker.exact.is_valid(q))
    if kind == OPEN_VALID:
        return int(checker.open_valid(q, margins))
    if kind == PAIRS_VALID:
        return int(checker.pairs_open_valid(q, margins))
    checker.open_distances(q, margins, exact=kind == EXACT_DISTANCES)
    return 1


@numba.njit(cache=True)
def call(token, kind, q, margins):  # pragma: no cover - compiled
    """1 if the query `kind` passes at q for the checker under `token`, else 0."""
    with numba.objmode(v="int64"):
        v = _answer(token, kind, q, margins)
    return v


def warm_up(checker) -> None:
    """Set up the call back (on its first use, numba builds the way out of compiled code)."""
    q = checker.robot.neutral()
    counts = checker.checks, checker.exact_checks
    with registered(checker) as token:
        call(token, VALID, q, np.zeros(len(checker.pairs)))
        call(token, OPEN_VALID, q, np.ones(len(checker.pairs)))
    checker.checks, checker.exact_checks = counts


__all__ = [
    "DISTANCES",
    "EXACT_DISTANCES",
    "OPEN_VALID",
    "PAIRS_VALID",
    "VALID",
    "call",
    "registered",
    "warm_up",
]
