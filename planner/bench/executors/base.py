"""What every executor shares: the slot interface and the scheduler that keeps slots busy.

A slot runs one task at a time and always returns a record (a crash or a hang is a
record too). The scheduler keeps every slot busy with batches of runs of one problem
(so a worker reuses the problem it built) and hands each record to the caller's
thread as soon as it exists, which writes it to the database.
"""

from __future__ import annotations

import queue
import threading
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

from planner.bench.runs import RunKey, RunRecord, RunTask
from planner.bench.worker import Stopped
from planner.errors import InvalidValue


@dataclass(frozen=True)
class RunStarted:
    """An attempt process started for a run (local executor only)."""

    key: RunKey
    pid: int  # the attempt's process
    worker_pid: int  # the warm worker that forked it


class Slot(Protocol):
    """Runs one task at a time."""

    def run(self, task: RunTask) -> RunRecord:
        """The task's record (raise `Stopped` when the experiment stops)."""

    def close(self, *, final: bool = False) -> None:
        """Release the slot's processes; `final`: for good."""


@dataclass(frozen=True)
class _SlotFailed:
    """A slot's thread raised: the caller's thread re-raises it."""

    error: BaseException


@dataclass(frozen=True)
class _SlotDone:
    """A slot's thread found no more work (or was stopped)."""


# What the slots' threads tell the caller's thread.
_Event = RunRecord | RunStarted | _SlotFailed | _SlotDone


class Executor(ABC):
    """Creates slots; `execute` is shared by every executor."""

    def __init__(self, workers: int | None = None):
        if workers is not None and (
            isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
        ):
            raise InvalidValue("--workers", f"expected a positive integer, got {workers!r}")
        self.workers = workers

    @abstractmethod
    def default_workers(self) -> int:
        """How many slots to run when the user does not say."""

    @abstractmethod
    def make_slot(self, stop: threading.Event, on_started: Callable[[RunStarted], None]) -> Slot:
        """A new slot."""

    def shutdown(self) -> None:  # noqa: B027 - most executors start nothing to release
        """Release what the executor started (called once, at the end)."""

    def execute(
        self,
        batches: Sequence[Sequence[RunTask]],
        on_record: Callable[[RunRecord], None],
        on_started: Callable[[RunStarted], None] | None = None,
    ) -> None:
        """Run every batch; `on_record` and `on_started` are called in the caller's thread."""
        n = min(self.workers or self.default_workers(), len(batches))
        if n == 0:
            return
        stop = threading.Event()
        events: queue.Queue[_Event] = queue.Queue()
        todo: queue.Queue[Sequence[RunTask]] = queue.Queue()
        for b in batches:
            todo.put(b)
        slots = [self.make_slot(stop, events.put) for _ in range(n)]

        def serve(slot: Slot) -> None:
            try:
                while not stop.is_set():
                    try:
                        batch = todo.get_nowait()
                    except queue.Empty:
                        return
                    for task in batch:
                        events.put(slot.run(task))
            except Stopped:
                pass
            except BaseException as e:  # noqa: BLE001 - handed to the caller's thread
                events.put(_SlotFailed(e))
            finally:
                events.put(_SlotDone())

        threads = [threading.Thread(target=serve, args=(s,), daemon=True) for s in slots]
        for t in threads:
            t.start()
        running = len(threads)
        try:
            while running:
                match events.get():
                    case RunRecord() as record:
                        on_record(record)
                    case RunStarted() as started:
                        if on_started is not None:
                            on_started(started)
                    case _SlotFailed(error=error):
                        raise error
                    case _SlotDone():
                        running -= 1
        finally:
            stop.set()
            for s in slots:
                s.close(final=True)
            for t in threads:
                t.join(timeout=10)
