"""The Ray executor (`pip install 'planner[ray]'`): one actor per slot, local or remote cluster.

Each actor owns a `WorkerHandle`, i.e. the same warm worker process and forked attempts
as the local executor, so a run executes the same code on either and gives the same
record. Every node needs the `planner` package and the problem files at the same paths.

The only module that imports `ray`, an optional and heavy dependency: `_ray()` imports
it when a Ray executor is made, never at import time.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from types import ModuleType
from typing import Any

from planner.bench.executors.base import Executor, RunStarted, Slot
from planner.bench.runs import Outcome, RunRecord, RunTask, failed_record
from planner.bench.worker import LOAD_ALLOWANCE, STARTUP_TIMEOUT, Stopped, WorkerHandle
from planner.errors import ExecutorUnavailable


def _ray() -> ModuleType:
    """The `ray` module, imported on first use; `ExecutorUnavailable` if it is not installed."""
    try:
        import ray  # deferred on purpose: optional and heavy
    except ModuleNotFoundError as e:
        if e.name != "ray":
            raise
        raise ExecutorUnavailable(
            "ray", "ray is not installed (pip install 'planner[ray]')"
        ) from None
    return ray


class _BenchActor:
    """Runs tasks on a warm worker process of its node."""

    def __init__(self):
        self.handle = WorkerHandle()

    def run(self, task: RunTask) -> RunRecord:
        """The task's record."""
        return self.handle.run(task)


class RaySlot:
    """A slot backed by one Ray actor; a dead or unresponsive actor is replaced."""

    def __init__(self, actor_class: Any, stop: threading.Event):
        self.actor_class = actor_class  # `_BenchActor` as a Ray actor class
        self.stop = stop
        self.actor = None

    def run(self, task: RunTask) -> RunRecord:
        """The task's record, computed by the actor."""
        ray = _ray()
        if self.stop.is_set():
            raise Stopped()
        if self.actor is None:
            self.actor = self.actor_class.remote()
        t0 = time.monotonic()
        ref = self.actor.run.remote(task)
        deadline = t0 + task.hard_limit + LOAD_ALLOWANCE + STARTUP_TIMEOUT
        while True:
            if self.stop.is_set():
                raise Stopped()
            ready, _ = ray.wait([ref], timeout=0.25)
            if ready:
                try:
                    return ray.get(ref)
                except ray.exceptions.RayActorError as e:
                    self.close()
                    return failed_record(
                        task,
                        Outcome.CRASHED,
                        f"the Ray actor died: {e}",
                        wall_time=time.monotonic() - t0,
                    )
            if time.monotonic() > deadline:
                self.close()
                return failed_record(
                    task,
                    Outcome.KILLED,
                    "the Ray actor stopped answering and was killed",
                    wall_time=time.monotonic() - t0,
                )

    def close(self, *, final: bool = False) -> None:
        """Kill the actor (and with it its worker process)."""
        if self.actor is not None:
            _ray().kill(self.actor)
            self.actor = None


class RayExecutor(Executor):
    """Runs on a Ray cluster: `address=None` starts a local one, "auto" joins a running one."""

    def __init__(self, workers: int | None = None, *, address: str | None = None):
        super().__init__(workers)
        ray = _ray()
        self._started = False
        try:
            if not ray.is_initialized():
                ray.init(
                    address=address,
                    num_cpus=workers if address is None else None,
                    include_dashboard=False,
                    log_to_driver=False,
                    configure_logging=False,
                )
                self._started = True
        except (ConnectionError, RuntimeError, ValueError) as e:
            raise ExecutorUnavailable(
                "ray", f"cannot connect to {address or 'a local cluster'} ({e})"
            ) from None
        self._actor_class = ray.remote(num_cpus=1, max_restarts=0)(_BenchActor)

    def default_workers(self) -> int:
        """One per CPU of the cluster."""
        return max(1, int(_ray().cluster_resources().get("CPU", 1)))

    def make_slot(self, stop: threading.Event, on_started: Callable[[RunStarted], None]) -> Slot:
        """A slot whose actor starts on its first run (Ray reports no attempt processes)."""
        return RaySlot(self._actor_class, stop)

    def shutdown(self) -> None:
        """Disconnect (and stop the local cluster if this executor started it)."""
        if self._started:
            _ray().shutdown()
            self._started = False
