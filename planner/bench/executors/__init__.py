"""Executors: where runs execute. One scheduler (`base`), two kinds of slots.

`local` runs warm worker processes on this machine; `ray` runs them inside Ray actors
on a cluster (`ray` itself, an optional dependency, is imported only when a Ray
executor is made).
"""

from __future__ import annotations

from planner.bench.executors.base import Executor, RunStarted, Slot
from planner.bench.executors.local import LocalExecutor
from planner.bench.executors.ray import RayExecutor
from planner.errors import UnknownName

_CLASSES: dict[str, type[LocalExecutor | RayExecutor]] = {
    "local": LocalExecutor,
    "ray": RayExecutor,
}
EXECUTORS = tuple(_CLASSES)


def make_executor(name: str, workers: int | None = None, address: str | None = None) -> Executor:
    """An executor by name: "local" (process pool) or "ray" (needs `pip install .[ray]`)."""
    try:
        cls = _CLASSES[name]
    except KeyError:
        raise UnknownName(name, EXECUTORS) from None
    return cls(workers, address=address)


__all__ = [
    "EXECUTORS",
    "Executor",
    "LocalExecutor",
    "RayExecutor",
    "RunStarted",
    "Slot",
    "make_executor",
]
