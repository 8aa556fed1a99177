"""Warm workers: a process that keeps robots and scenes, and runs each attempt in a fork of itself.

Two layers of protection, so a crash or a hang costs one run and nothing else:

- the warm worker forks a child per run (the child inherits the built problem and
  collision checkers for free) and kills it with SIGKILL when it overruns the run's
  hard limit; a child that dies (segfault, abort) is recorded as crashed with the
  signal and the last lines it wrote to stderr;
- the coordinator side (`WorkerHandle`) watches the warm worker itself: if it dies or
  stops answering, the run in flight is recorded as failed and a fresh worker is started.

The worker is a clean interpreter (no inherited threads) that imports this module and
calls `worker_main`; the two sides talk over a socket pair: the coordinator sends
`RunTask`s, the worker answers with the messages below (pickled).
"""

from __future__ import annotations

import ctypes
import dataclasses
import enum
import os
import pickle
import select
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import IO, NoReturn

from planner.bench.problems import ProblemLoader
from planner.bench.runs import (
    Outcome,
    RunKey,
    RunRecord,
    RunTask,
    execute_run,
    failed_record,
    recheck_motion,
    worker_id,
)
from planner.errors import InputError, PlannerError

_PR_SET_PDEATHSIG = 1
LOAD_ALLOWANCE = 120.0  # [s] for building a problem in a worker, beyond the run's hard limit
STARTUP_TIMEOUT = 120.0  # [s] for a worker to import the library and say it is ready
REPORT_ALLOWANCE = 30.0  # [s] after an attempt started, beyond its hard limit, for the record

# The worker's entry point. It imports this module rather than running it as `__main__`, so
# the message classes unpickle under their real name on the coordinator's side.
_WORKER_MAIN = (
    "import sys; from planner.bench.worker import worker_main; worker_main(int(sys.argv[1]))"
)


@dataclass(frozen=True)
class Ready:
    """The worker imported the library and waits for tasks."""

    pid: int  # the warm worker's process


@dataclass(frozen=True)
class Started:
    """The attempt process of the current task started."""

    pid: int  # the attempt's process


@dataclass(frozen=True)
class Done:
    """The current task's record (whatever happened to its attempt)."""

    record: RunRecord


Message = Ready | Started | Done


class Lost(enum.Enum):
    """Why no message came from the worker."""

    DIED = "died"  # its end of the socket closed
    SILENT = "silent"  # nothing before the deadline: it hangs


class Stopped(Exception):
    """The experiment is stopping: the run in flight is abandoned, not recorded."""


@dataclass(frozen=True)
class AttemptExit:
    """How a forked attempt ended, as its parent saw it."""

    output: bytes  # what the child wrote to its result pipe (a pickled record)
    status: int  # as `os.waitpid` returns it
    killed: bool  # True if the parent killed it at the hard limit
    wall_time: float  # [s] from fork to exit


def _die_with_parent() -> None:
    """Ask Linux to SIGKILL this process when its parent dies (no orphans after a kill)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: the pipe's EOF still stops the worker
        pass


def _describe_exit(status: int) -> str:
    if os.WIFSIGNALED(status):
        return f"the run's process was killed by {signal.Signals(os.WTERMSIG(status)).name}"
    return f"the run's process exited with code {os.WEXITSTATUS(status)} without a result"


def _tail(f: IO[bytes], limit: int = 400) -> str:
    """The last `limit` bytes of a file, on one line."""
    f.seek(0, os.SEEK_END)
    size = f.tell()
    f.seek(max(0, size - limit))
    text = f.read().decode("utf-8", "replace").strip()
    return " ".join(text.split())


def run_attempt(
    task: RunTask,
    loader: ProblemLoader,
    notify: Callable[[int], None],
    *,
    close_in_child: tuple[int, ...] = (),
) -> RunRecord:
    """Run `task` in a forked child with a hard time limit; always returns a record.

    `notify(pid)` is told the child's process id as soon as it exists.
    `close_in_child`: descriptors the child must not hold (the worker's socket: the
    coordinator must see it close when the worker dies).
    """
    unbuildable = _build(task, loader)
    if unbuildable is not None:
        return unbuildable
    with tempfile.TemporaryFile() as err:
        exit_ = _attempt(task, loader, notify, err, close_in_child)
        rec = _record_of_exit(task, exit_, err)
    return dataclasses.replace(rec, wall_time=exit_.wall_time, worker=worker_id())


def _build(task: RunTask, loader: ProblemLoader) -> RunRecord | None:
    """Build the problem and its checkers before forking (every attempt inherits them).

    None if they were built; else the record of a run whose problem cannot be built.
    """
    try:
        loader.problem(task.problem, task.goal)
        loader.checker(task.problem, task.settings.motion)
        if task.recheck.enabled:
            loader.checker(task.problem, recheck_motion(task))
    except Exception as e:  # noqa: BLE001 - a problem that cannot be built is a recorded run
        outcome = Outcome.INVALID_INPUT if isinstance(e, InputError) else Outcome.ERROR
        return failed_record(task, outcome, f"could not build the problem: {e}")
    return None


def _attempt(
    task: RunTask,
    loader: ProblemLoader,
    notify: Callable[[int], None],
    err: IO[bytes],
    close_in_child: tuple[int, ...],
) -> AttemptExit:
    """Fork the attempt, read its result until it exits or overruns the hard limit, reap it."""
    r, w = os.pipe()
    t0 = time.perf_counter()
    pid = os.fork()
    if pid == 0:
        _child(task, loader, w, err, (r, *close_in_child))  # never returns
    os.close(w)
    notify(pid)
    chunks: list[bytes] = []
    deadline = t0 + task.hard_limit
    killed = False
    try:
        while True:
            left = deadline - time.perf_counter()
            if left <= 0:
                os.kill(pid, signal.SIGKILL)
                killed = True
                break
            ready, _, _ = select.select([r], [], [], min(left, 1.0))
            if ready:
                chunk = os.read(r, 1 << 16)
                if not chunk:
                    break
                chunks.append(chunk)
    finally:
        os.close(r)
        _, status = os.waitpid(pid, 0)
    return AttemptExit(b"".join(chunks), status, killed, time.perf_counter() - t0)


def _child(
    task: RunTask, loader: ProblemLoader, out_fd: int, err: IO[bytes], close: tuple[int, ...]
) -> NoReturn:
    """The forked attempt: execute the run, write its pickled record to `out_fd`, exit.

    `close`: the parent's descriptors this process must not hold. Nothing here may
    return into the parent's code: every path ends in `os._exit`.
    """
    code = 0
    try:
        for fd in close:
            os.close(fd)
        _die_with_parent()
        os.dup2(err.fileno(), 2)
        try:
            record = execute_run(task, loader)
        except BaseException as e:  # noqa: BLE001 - reported, never raised
            last = traceback.format_exception_only(type(e), e)[-1].strip()
            record = failed_record(task, Outcome.ERROR, f"exception in the run: {last}")
        data = pickle.dumps(record, protocol=pickle.HIGHEST_PROTOCOL)
        with os.fdopen(out_fd, "wb") as out:
            out.write(data)
    except BaseException:  # noqa: BLE001
        code = 3
    finally:
        os._exit(code)


def _record_of_exit(task: RunTask, exit_: AttemptExit, err: IO[bytes]) -> RunRecord:
    """The attempt's own record, or a killed / crashed record saying why there is none."""
    if exit_.killed:
        return failed_record(
            task,
            Outcome.KILLED,
            f"exceeded the hard time limit of {task.hard_limit:g} s and was killed",
        )
    status = exit_.status
    if os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0 and exit_.output:
        return pickle.loads(exit_.output)
    tail = _tail(err)
    message = _describe_exit(status) + (f"; stderr: {tail}" if tail else "")
    return failed_record(task, Outcome.CRASHED, message)


def worker_main(fd: int) -> None:
    """The warm worker's loop: send `Ready`, then per task `Started` and `Done`."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C stops the coordinator, which stops us
    _die_with_parent()
    conn = Connection(fd)
    loader = ProblemLoader()
    conn.send(Ready(os.getpid()))
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        record = run_attempt(
            task, loader, lambda pid: conn.send(Started(pid)), close_in_child=(fd,)
        )
        try:
            conn.send(Done(record))
        except OSError:
            return


class WorkerHandle:
    """The coordinator's side of one warm worker: `run(task)` returns a record whatever happens.

    `stop` (a threading.Event) abandons the run in flight: `run` raises `Stopped`.
    `on_started(key, pid)` is told the process id of each attempt as it starts.
    """

    def __init__(
        self,
        *,
        stop: threading.Event | None = None,
        on_started: Callable[[RunKey, int], None] | None = None,
    ):
        self.stop = stop or threading.Event()
        self.on_started = on_started
        self.proc: subprocess.Popen | None = None
        self.conn: Connection | None = None
        self.pid = 0  # the warm worker's process, once it said it is ready
        self._lock = threading.Lock()  # `close` may come from another thread than `run`
        self._closed = False

    def _start(self) -> None:
        with self._lock:
            if self._closed or self.stop.is_set():
                raise Stopped()
            self._spawn()
        try:
            msg = self._receive(time.monotonic() + STARTUP_TIMEOUT)
        except Stopped:
            self.close()
            raise
        if not isinstance(msg, Ready):
            code = self.proc.poll() if self.proc is not None else None
            self.close()
            raise PlannerError(f"a bench worker failed to start (exit code {code})")
        self.pid = msg.pid

    def _spawn(self) -> None:
        ours, theirs = socket.socketpair()
        env = dict(os.environ)
        root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        self.proc = subprocess.Popen(
            [sys.executable, "-c", _WORKER_MAIN, str(theirs.fileno())],
            pass_fds=[theirs.fileno()],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env=env,
        )
        theirs.close()
        self.conn = Connection(ours.detach())

    def _receive(self, deadline: float) -> Message | Lost:
        """The next message, or why none came before `deadline`."""
        conn = self.conn
        while True:
            if self.stop.is_set():
                raise Stopped()
            left = deadline - time.monotonic()
            if left <= 0:
                return Lost.SILENT
            try:
                if conn is None:  # closed by `close()` before this call
                    raise EOFError
                if wait([conn], timeout=min(left, 0.25)):
                    return conn.recv()
            except (EOFError, OSError, ValueError, TypeError):  # died, or closed by `close()`
                if self.stop.is_set():
                    raise Stopped() from None
                return Lost.DIED

    def run(self, task: RunTask) -> RunRecord:
        """Execute `task` on the worker (started on first use, restarted after a failure)."""
        if self.stop.is_set():
            raise Stopped()
        if self.proc is None:
            self._start()
        t0 = time.perf_counter()
        assert self.conn is not None  # set with the process by `_start`
        try:
            self.conn.send(task)
        except OSError:
            return self._lost(task, t0, Lost.SILENT)
        deadline = time.monotonic() + task.hard_limit + LOAD_ALLOWANCE
        while True:
            match self._receive(deadline):
                case Lost() as lost:
                    return self._lost(task, t0, lost)
                case Started(pid=pid):
                    if self.on_started is not None:
                        self.on_started(task.key, pid)
                    deadline = time.monotonic() + task.hard_limit + REPORT_ALLOWANCE
                case Done(record=record):
                    return record

    def _lost(self, task: RunTask, t0: float, lost: Lost) -> RunRecord:
        """Record the run in flight as failed and retire the worker (a new one starts next run).

        A worker whose socket closed died (its exit code says how); a silent one hangs
        and is killed.
        """
        code = None
        if lost is Lost.DIED:
            assert self.proc is not None  # the worker `run` started
            try:
                code = self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
        if code is None:
            outcome, reason = Outcome.KILLED, "the worker stopped answering and was killed"
        elif code < 0:
            outcome, reason = (
                Outcome.CRASHED,
                f"the worker process was killed by {signal.Signals(-code).name}",
            )
        else:
            outcome, reason = Outcome.CRASHED, f"the worker process exited with code {code}"
        self.close()
        return failed_record(
            task, outcome, reason, wall_time=time.perf_counter() - t0, worker=worker_id(self.pid)
        )

    def close(self, *, final: bool = False) -> None:
        """Stop the worker (and with it any attempt it runs); `final`: no restart after this."""
        with self._lock:
            self._closed = self._closed or final
            self._close()

    def _close(self) -> None:
        if self.conn is not None:
            try:
                self.conn.close()
            except OSError:
                pass
            self.conn = None
        if self.proc is not None:
            if self.proc.poll() is None:
                self.proc.kill()
            self.proc.wait()
            self.proc = None
