"""The background job of `planner plan`'s first run: compile what a plan needs, write nothing else.

Started detached by `planner.cli.first_run.start_job` with the plan command's words:
it loads the same problem and runs `plan()` on it with compiling on, which compiles and
caches (in `$PLANNER_CACHE`) every kernel the problem's plan loads before its clock
starts (the checker's, the compiled RRT-Connect's and simplifier's, the IK loop's),
then stops after one collision check: the plan itself is not wanted, and no output file
of the command is written. One job per cache at a time: it holds the job lock
(`first_run.hold_job_lock`, handed over by the command that started it); niced, so the
foreground keeps the cores. Its lines go to `first_run.job_log_path()`.
"""

from __future__ import annotations

import dataclasses
import os
import resource
import sys
import time
from typing import TextIO

from planner.cli import build_parser, first_run, one_line
from planner.cli.plan import load_problem
from planner.collision import jit
from planner.errors import PlannerError
from planner.planning import plan


def _lock() -> TextIO | None:
    """The job lock: handed over by `first_run.start_job`, else taken here (None: held)."""
    fd = os.environ.pop(first_run.LOCK_FD_VARIABLE, None)
    if fd is not None:
        return os.fdopen(int(fd), "a+", encoding="utf-8")
    return first_run.hold_job_lock()


def main(argv: list[str]) -> int:
    """Compile the kernels of `planner <argv>` (a plan command); 0 also if a job runs already."""
    lock = _lock()
    if lock is None:
        print("planner compile job: another job is compiling; nothing to do", flush=True)
        return 0
    with lock:
        os.nice(10)
        t0 = time.perf_counter()
        print(f"planner compile job {os.getpid()}: planner {' '.join(argv)}", flush=True)
        args = build_parser("plan").parse_args(argv)
        loaded = load_problem(args)
        settings = dataclasses.replace(loaded.settings, check_budget=1)
        try:
            with jit.quiet():
                plan(loaded.problem, settings)
        except PlannerError as e:  # bad input: what was loaded before it stays cached
            print(f"planner compile job {os.getpid()}: stopped: {one_line(e)}", flush=True)
            return 1
        seconds = time.perf_counter() - t0
        use = resource.getrusage(resource.RUSAGE_SELF)
        cpu = use.ru_utime + use.ru_stime
        done = f"done in {seconds:.1f} s, {cpu:.1f} s CPU"
        print(f"planner compile job {os.getpid()}: {done}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
