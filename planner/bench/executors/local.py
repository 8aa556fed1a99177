"""The local executor: a pool of warm worker processes on this machine."""

from __future__ import annotations

import os
import threading
from collections.abc import Callable

from planner.bench.executors.base import Executor, RunStarted, Slot
from planner.bench.worker import WorkerHandle
from planner.errors import InvalidValue


class LocalExecutor(Executor):
    """A pool of warm worker processes on this machine (one per core by default)."""

    def __init__(self, workers: int | None = None, *, address: str | None = None):
        if address is not None:  # the same arguments as every executor, for `make_executor`
            raise InvalidValue("--address", "only with --executor ray")
        super().__init__(workers)

    def default_workers(self) -> int:
        """One per core this process may use."""
        try:
            return len(os.sched_getaffinity(0))
        except AttributeError:
            return os.cpu_count() or 1

    def make_slot(self, stop: threading.Event, on_started: Callable[[RunStarted], None]) -> Slot:
        """A warm worker process (started on its first run)."""
        handle = WorkerHandle(stop=stop)
        handle.on_started = lambda key, pid: on_started(RunStarted(key, pid, handle.pid))
        return handle
